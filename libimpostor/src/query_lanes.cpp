// The query's lane kernels (lanes_kernels.h), compiled once per instruction set, and the
// choice among them at run time (cpuid, as meshoptimizer does: the SSE2 copy runs on every
// x86-64 CPU, the AVX2 one where the CPU has it).
//
// Every header comes before the AVX2 target region, so that nothing but the kernels'
// own copy is compiled for AVX2: an inline function of a header keeps its baseline code.
#include "query_lanes.h"

#include <cstddef>
#include <cstdlib>
#include <cstring>

#include "bc4.h"
#include "lanes.h"
#include "query.h"
#include "sampling.h"

namespace impostor::detail {

#if defined(PCSO_INTERNAL_HAVE_LANES)
namespace sse2 {
using L = Sse2Lanes;
#include "lanes_kernels.h"
// (after the kernels: they use their F)
#include "lanes_bc4.h"
#include "lanes_candidates.h"
}  // namespace sse2

PCSO_INTERNAL_AVX2_BEGIN
namespace avx2 {
using L = Avx2Lanes;
#include "lanes_kernels.h"
// (after the kernels: they use their F)
#include "lanes_bc4.h"
#include "lanes_candidates.h"
}  // namespace avx2
PCSO_INTERNAL_AVX2_END
#endif

namespace {

// The best path of this CPU and build.
uint32_t cpu_simd() {
#if defined(PCSO_INTERNAL_HAVE_LANES)
  __builtin_cpu_init();
  // (The AVX2 region's other instruction sets: every AVX2 CPU we know of has them.)
  const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("popcnt") &&
                    __builtin_cpu_supports("bmi") && __builtin_cpu_supports("bmi2");
  return avx2 ? IMP_SIMD_AVX2 : IMP_SIMD_SSE2;
#else
  return IMP_SIMD_SCALAR;
#endif
}

// IMP_SIMD_AUTO: the CPU's best, or the lower path IMPOSTOR_SIMD names.
uint32_t auto_simd(uint32_t best) {
  const char* env = std::getenv("IMPOSTOR_SIMD");
  if (env == nullptr) return best;
  uint32_t asked = best;
  if (std::strcmp(env, "scalar") == 0) asked = IMP_SIMD_SCALAR;
  if (std::strcmp(env, "sse2") == 0) asked = IMP_SIMD_SSE2;
  return asked < best ? asked : best;
}

}  // namespace

uint32_t resolve_simd(uint32_t requested) {
  // Function-local statics: read once, thread-safe initialisation.
  static const uint32_t best = cpu_simd();
  static const uint32_t automatic = auto_simd(best);
  if (requested == IMP_SIMD_AUTO) return automatic;
  return requested < best ? requested : best;
}

uint32_t lane_width(uint32_t simd) {
  return simd == IMP_SIMD_AVX2 ? 8u : simd == IMP_SIMD_SSE2 ? 4u : 1u;
}

uint32_t classify_shafts(uint32_t simd, const imp_asset& a, const QueryParams& q,
                         const imp_shaft* shafts, uint32_t n, uint32_t* flags, uint32_t* cells) {
#if defined(PCSO_INTERNAL_HAVE_LANES)
  const uint32_t met = simd == IMP_SIMD_AVX2 ? avx2::classify_shafts(a, q, shafts, n, flags, cells)
                                             : sse2::classify_shafts(a, q, shafts, n, flags, cells);
  // The lanes test the box; an end in it is refined by the mesh's polytope as in
  // cull_and_classify.
  for (uint32_t i = 0; i < n; ++i) {
    if ((met >> i & 1u) != 0 && (flags[i] & IMP_FLAG_ENDPOINT_INSIDE) != 0 &&
        !end_in_mesh_bound(a, 0, shafts[i]))
      flags[i] &= ~IMP_FLAG_ENDPOINT_INSIDE;
  }
  return met;
#else
  (void)simd;
  uint32_t met = 0;
  for (uint32_t i = 0; i < n; ++i) {
    flags[i] = 0;
    if (cull_and_classify(a, shafts[i], flags[i])) {
      met |= 1u << i;
      cells[i] = candidate_cell(a, q, shafts[i]);
    } else {
      flags[i] = IMP_FLAG_CULLED;
    }
  }
  return met;
#endif
}

bool candidate_lanes_fit(const imp_asset& a) {
  // Record index << record shift, as a 32-bit signed integer.
  constexpr uint64_t kMax = uint64_t{1} << 31;
  return uint64_t{a.planes.size()} * sizeof(Plane) / sizeof(float) < kMax &&
         uint64_t{a.levels.size()} * sizeof(Level) / sizeof(float) < kMax && a.size < kMax;
}

void candidate_lookups(uint32_t simd, const imp_asset& a, const float* center, uint32_t top,
                       bool by_envelope, const imp_shaft* shafts, CandidateBlock& b, uint32_t n) {
#if defined(PCSO_INTERNAL_HAVE_LANES)
  if (simd == IMP_SIMD_AVX2)
    return avx2::candidate_lookups(a, center, top, by_envelope, shafts, b, n);
  return sse2::candidate_lookups(a, center, top, by_envelope, shafts, b, n);
#else
  (void)simd, (void)a, (void)center, (void)top, (void)by_envelope, (void)shafts, (void)b, (void)n;
#endif
}

bool stage_lookups(uint32_t simd, const imp_asset& a, CandidateBlock& b, uint32_t n,
                   uint32_t encoding) {
#if defined(PCSO_INTERNAL_HAVE_LANES)
  const bool avx2 = simd == IMP_SIMD_AVX2;
  switch (encoding) {
    case PCSO_ENCODING_UNORM8:
      return avx2 ? avx2::stage_lookups<PCSO_ENCODING_UNORM8>(a, b, n)
                  : sse2::stage_lookups<PCSO_ENCODING_UNORM8>(a, b, n);
    case PCSO_ENCODING_UNORM16:
      return avx2 ? avx2::stage_lookups<PCSO_ENCODING_UNORM16>(a, b, n)
                  : sse2::stage_lookups<PCSO_ENCODING_UNORM16>(a, b, n);
    case PCSO_ENCODING_HALF:
      return avx2 ? avx2::stage_lookups<PCSO_ENCODING_HALF>(a, b, n)
                  : sse2::stage_lookups<PCSO_ENCODING_HALF>(a, b, n);
    case PCSO_ENCODING_BC4:
      return avx2 ? avx2::stage_lookups<PCSO_ENCODING_BC4>(a, b, n)
                  : sse2::stage_lookups<PCSO_ENCODING_BC4>(a, b, n);
    default:
      return avx2 ? avx2::stage_lookups<PCSO_ENCODING_FLOAT>(a, b, n)
                  : sse2::stage_lookups<PCSO_ENCODING_FLOAT>(a, b, n);
  }
#else
  (void)simd, (void)a, (void)b, (void)n, (void)encoding;
  return true;
#endif
}

void pair_coverages(uint32_t simd, CandidateBlock& b, uint32_t n, float raw_scale, TapForm form) {
#if defined(PCSO_INTERNAL_HAVE_LANES)
  if (simd == IMP_SIMD_AVX2) {
    switch (form) {
      case kTapBytes: return avx2::pair_coverages<kTapBytes>(b, n, raw_scale);
      case kTapFloats: return avx2::pair_coverages<kTapFloats>(b, n, raw_scale);
      default: return avx2::pair_coverages<kTapBc4>(b, n, raw_scale);
    }
  }
  switch (form) {
    case kTapBytes: return sse2::pair_coverages<kTapBytes>(b, n, raw_scale);
    case kTapFloats: return sse2::pair_coverages<kTapFloats>(b, n, raw_scale);
    default: return sse2::pair_coverages<kTapBc4>(b, n, raw_scale);
  }
#else
  (void)simd, (void)b, (void)n, (void)raw_scale, (void)form;
#endif
}

void shaft_answers(uint32_t simd, CandidateBlock& b, uint32_t n) {
#if defined(PCSO_INTERNAL_HAVE_LANES)
  if (simd == IMP_SIMD_AVX2) return avx2::shaft_answers(b, n);
  return sse2::shaft_answers(b, n);
#else
  (void)simd, (void)b, (void)n;
#endif
}

}  // namespace impostor::detail
