// The SIMD width as a type: a few wrappers of one register of floats, so that a kernel is
// written once (a template over the wrapper) and runs on 4 lanes (SSE2, every x86-64 CPU)
// or 8 (AVX2, chosen at run time). Each wrapper's operations are the IEEE operations of the
// scalar code, lane by lane (min and max with the SSE semantics: min(a, b) = a < b ? a : b,
// max(a, b) = a > b ? a : b), and none fuses a multiply with an add, so a kernel gives every
// lane the bits the one-shaft code gives it. Integer lanes (I) carry indices and exponent
// bits; gather(base, index) reads base[index] per lane (one load per lane), gather4 the four
// floats from there (one load per lane and a transpose).
//
// The AVX2 wrapper is compiled for AVX2 inside a target region; its functions may only be
// called from code of the same region (query_lanes.cpp includes the kernels once per
// instruction set, each copy in its own namespace).
#pragma once

#include <climits>
#include <cstdint>

#include "impostor/impostor.h"

#if defined(__SSE2__) && defined(__GNUC__)
#define PCSO_INTERNAL_HAVE_LANES 1
#include <immintrin.h>
// A region of code compiled for AVX2, POPCNT, BMI1 and BMI2 whatever the build's flags:
// only code that runs after the cpuid check (for all four) may live in it.
#if defined(__clang__)
// (_Pragma takes one string literal: a line of its own.)
// clang-format off
#define PCSO_INTERNAL_AVX2_BEGIN \
  _Pragma("clang attribute push(__attribute__((target(\"avx2,popcnt,bmi,bmi2\"))), apply_to = function)")
// clang-format on
#define PCSO_INTERNAL_AVX2_END _Pragma("clang attribute pop")
#else
#define PCSO_INTERNAL_AVX2_BEGIN \
  _Pragma("GCC push_options") _Pragma("GCC target(\"avx2,popcnt,bmi,bmi2\")")
#define PCSO_INTERNAL_AVX2_END _Pragma("GCC pop_options")
#endif
// One function compiled for POPCNT (the AVX2 region's CPUs have it): what it inlines counts
// bits with the instruction (compilers turn popcount64's arithmetic into it), what it calls
// out of line keeps its baseline code.
#define PCSO_INTERNAL_POPCNT_FUNCTION __attribute__((target("popcnt")))
#endif

namespace impostor::detail {

// The SIMD path an imp_query_config::simd value asks for, lowered to what this CPU and
// build have (and, for IMP_SIMD_AUTO, to what the environment variable IMPOSTOR_SIMD
// names: scalar, sse2 or avx2). Never above the CPU's.
uint32_t resolve_simd(uint32_t requested);

#if defined(PCSO_INTERNAL_HAVE_LANES)
struct Sse2Lanes {
  static constexpr uint32_t kWidth = 4;
  static constexpr bool kPopcount = false;  // code of this path may use POPCNT
  static constexpr bool kPermute = false;   // lookup8x2 is a permute (not a load per lane)
  using F = __m128;
  static F set1(float x) { return _mm_set1_ps(x); }
  static F zero() { return _mm_setzero_ps(); }
  static F load(const float* p) { return _mm_loadu_ps(p); }
  static void store(float* p, F a) { _mm_storeu_ps(p, a); }
  static F add(F a, F b) { return _mm_add_ps(a, b); }
  static F sub(F a, F b) { return _mm_sub_ps(a, b); }
  static F mul(F a, F b) { return _mm_mul_ps(a, b); }
  static F div(F a, F b) { return _mm_div_ps(a, b); }
  static F min(F a, F b) { return _mm_min_ps(a, b); }
  static F max(F a, F b) { return _mm_max_ps(a, b); }
  // Comparisons give all-ones lanes where true (false for NaN).
  static F ge(F a, F b) { return _mm_cmpge_ps(a, b); }
  static F le(F a, F b) { return _mm_cmple_ps(a, b); }
  static F lt(F a, F b) { return _mm_cmplt_ps(a, b); }
  static F eq(F a, F b) { return _mm_cmpeq_ps(a, b); }
  static F gt(F a, F b) { return _mm_cmpgt_ps(a, b); }
  static F and_(F a, F b) { return _mm_and_ps(a, b); }
  static F or_(F a, F b) { return _mm_or_ps(a, b); }
  static F xor_(F a, F b) { return _mm_xor_ps(a, b); }
  static F select(F mask, F a, F b) {  // mask ? a : b
    return _mm_or_ps(_mm_and_ps(mask, a), _mm_andnot_ps(mask, b));
  }
  static F abs(F a) { return _mm_and_ps(a, _mm_castsi128_ps(_mm_set1_epi32(0x7fffffff))); }
  static uint32_t bits(F a) { return static_cast<uint32_t>(_mm_movemask_ps(a)); }
  static F neg(F a) { return _mm_xor_ps(a, _mm_castsi128_ps(_mm_set1_epi32(INT32_MIN))); }
  static F sqrt(F a) { return _mm_sqrt_ps(a); }
  // 32-bit integers (indices, exponent bits), and their bits seen as floats for select().
  using I = __m128i;
  static I load_i(const int32_t* p) { return _mm_loadu_si128(reinterpret_cast<const I*>(p)); }
  static void store_i(int32_t* p, I a) { _mm_storeu_si128(reinterpret_cast<I*>(p), a); }
  static I set1_i(int32_t x) { return _mm_set1_epi32(x); }
  static I add_i(I a, I b) { return _mm_add_epi32(a, b); }
  static I sub_i(I a, I b) { return _mm_sub_epi32(a, b); }
  template <int N>
  static I shl_i(I a) {
    return _mm_slli_epi32(a, N);
  }
  template <int N>
  static I shr_i(I a) {
    return _mm_srli_epi32(a, N);
  }
  // The low 32 bits of a b (SSE2 has no 32-bit multiply: two 64-bit ones and a shuffle).
  static I mullo_i(I a, I b) {
    const I even = _mm_mul_epu32(a, b);
    const I odd = _mm_mul_epu32(_mm_srli_epi64(a, 32), _mm_srli_epi64(b, 32));
    return _mm_unpacklo_epi32(_mm_shuffle_epi32(even, _MM_SHUFFLE(0, 0, 2, 0)),
                              _mm_shuffle_epi32(odd, _MM_SHUFFLE(0, 0, 2, 0)));
  }
  static F eq_i(I a, I b) { return _mm_castsi128_ps(_mm_cmpeq_epi32(a, b)); }
  static F lt_i(I a, I b) { return _mm_castsi128_ps(_mm_cmplt_epi32(a, b)); }
  static I as_i(F a) { return _mm_castps_si128(a); }
  static F as_f(I a) { return _mm_castsi128_ps(a); }
  static I trunc_i(F a) { return _mm_cvttps_epi32(a); }
  static F to_f(I a) { return _mm_cvtepi32_ps(a); }
  // base[index[i]] in lane i (no gather instruction before AVX2).
  static F gather(const float* base, I index) {
    alignas(16) int32_t k[4];
    store_i(k, index);
    return _mm_setr_ps(base[k[0]], base[k[1]], base[k[2]], base[k[3]]);
  }
  // 16-bit halves: lane i the sum of the products of the signed halves of a and b; each
  // unsigned half of a b >> 16.
  static I madd16(I a, I b) { return _mm_madd_epi16(a, b); }
  static I mulhi16(I a, I b) { return _mm_mulhi_epu16(a, b); }
  // table[row][index[i]] in lane i, row 1 where lane i of `row_one` is true, else 0, and
  // index[i] < 8 (SSE2 has no permute: a load per lane).
  static I lookup8x2(const int32_t (*table)[8], F row_one, I index) {
    alignas(16) int32_t k[4];
    store_i(k, index);
    const uint32_t r = bits(row_one);
    auto at = [&](int i) { return table[(r >> i) & 1][k[i] & 7]; };
    return _mm_setr_epi32(at(0), at(1), at(2), at(3));
  }
  // The low 32 bits of w[i] in lane i; of w[i] >> shift[i] (shift[i] < 64) in the second
  // form (SSE2 has no per-lane shift: one shift per lane).
  static I low_words(const uint64_t* w) {
    return _mm_castps_si128(
        _mm_shuffle_ps(_mm_castsi128_ps(_mm_loadu_si128(reinterpret_cast<const I*>(w))),
                       _mm_castsi128_ps(_mm_loadu_si128(reinterpret_cast<const I*>(w + 2))),
                       _MM_SHUFFLE(2, 0, 2, 0)));
  }
  static I low_words(const uint64_t* w, I shift) {
    // Each shift of both words of a register by one lane's count (the count's low 64 bits),
    // the lane's own word kept.
    const I low = _mm_set_epi32(0, 0, 0, -1);
    const I a = _mm_loadu_si128(reinterpret_cast<const I*>(w));
    const I b = _mm_loadu_si128(reinterpret_cast<const I*>(w + 2));
    const I high = _mm_srli_si128(shift, 8);
    const __m128 ab0 = _mm_shuffle_ps(_mm_castsi128_ps(_mm_srl_epi64(a, _mm_and_si128(shift, low))),
                                      _mm_castsi128_ps(_mm_srl_epi64(a, _mm_srli_epi64(shift, 32))),
                                      _MM_SHUFFLE(2, 0, 2, 0));  // w0 . . w1
    const __m128 ab1 = _mm_shuffle_ps(_mm_castsi128_ps(_mm_srl_epi64(b, _mm_and_si128(high, low))),
                                      _mm_castsi128_ps(_mm_srl_epi64(b, _mm_srli_epi64(high, 32))),
                                      _MM_SHUFFLE(2, 0, 2, 0));  // w2 . . w3
    return _mm_castps_si128(_mm_shuffle_ps(ab0, ab1, _MM_SHUFFLE(3, 0, 3, 0)));
  }
  // base[index[i] + j] in lane i of out[j], j < 4: four neighbouring fields of each lane's
  // record, one load per lane and a transpose.
  static void gather4(const float* base, I index, F (&out)[4]) {
    alignas(16) int32_t k[4];
    store_i(k, index);
    out[0] = _mm_loadu_ps(base + k[0]);
    out[1] = _mm_loadu_ps(base + k[1]);
    out[2] = _mm_loadu_ps(base + k[2]);
    out[3] = _mm_loadu_ps(base + k[3]);
    _MM_TRANSPOSE4_PS(out[0], out[1], out[2], out[3]);
  }
};

PCSO_INTERNAL_AVX2_BEGIN
struct Avx2Lanes {
  static constexpr uint32_t kWidth = 8;
  static constexpr bool kPopcount = true;
  static constexpr bool kPermute = true;
  using F = __m256;
  static F set1(float x) { return _mm256_set1_ps(x); }
  static F zero() { return _mm256_setzero_ps(); }
  static F load(const float* p) { return _mm256_loadu_ps(p); }
  static void store(float* p, F a) { _mm256_storeu_ps(p, a); }
  static F add(F a, F b) { return _mm256_add_ps(a, b); }
  static F sub(F a, F b) { return _mm256_sub_ps(a, b); }
  static F mul(F a, F b) { return _mm256_mul_ps(a, b); }
  static F div(F a, F b) { return _mm256_div_ps(a, b); }
  static F min(F a, F b) { return _mm256_min_ps(a, b); }
  static F max(F a, F b) { return _mm256_max_ps(a, b); }
  static F ge(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_GE_OQ); }
  static F le(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_LE_OQ); }
  static F lt(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_LT_OQ); }
  static F eq(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_EQ_OQ); }
  static F gt(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_GT_OQ); }
  static F and_(F a, F b) { return _mm256_and_ps(a, b); }
  static F or_(F a, F b) { return _mm256_or_ps(a, b); }
  static F xor_(F a, F b) { return _mm256_xor_ps(a, b); }
  static F select(F mask, F a, F b) { return _mm256_blendv_ps(b, a, mask); }
  static F abs(F a) { return _mm256_and_ps(a, _mm256_castsi256_ps(_mm256_set1_epi32(0x7fffffff))); }
  static uint32_t bits(F a) { return static_cast<uint32_t>(_mm256_movemask_ps(a)); }
  static F neg(F a) { return _mm256_xor_ps(a, _mm256_castsi256_ps(_mm256_set1_epi32(INT32_MIN))); }
  static F sqrt(F a) { return _mm256_sqrt_ps(a); }
  using I = __m256i;
  static I load_i(const int32_t* p) { return _mm256_loadu_si256(reinterpret_cast<const I*>(p)); }
  static void store_i(int32_t* p, I a) { _mm256_storeu_si256(reinterpret_cast<I*>(p), a); }
  static I set1_i(int32_t x) { return _mm256_set1_epi32(x); }
  static I add_i(I a, I b) { return _mm256_add_epi32(a, b); }
  static I sub_i(I a, I b) { return _mm256_sub_epi32(a, b); }
  template <int N>
  static I shl_i(I a) {
    return _mm256_slli_epi32(a, N);
  }
  template <int N>
  static I shr_i(I a) {
    return _mm256_srli_epi32(a, N);
  }
  static I mullo_i(I a, I b) { return _mm256_mullo_epi32(a, b); }
  static F eq_i(I a, I b) { return _mm256_castsi256_ps(_mm256_cmpeq_epi32(a, b)); }
  static F lt_i(I a, I b) { return _mm256_castsi256_ps(_mm256_cmpgt_epi32(b, a)); }
  static I as_i(F a) { return _mm256_castps_si256(a); }
  static F as_f(I a) { return _mm256_castsi256_ps(a); }
  static I trunc_i(F a) { return _mm256_cvttps_epi32(a); }
  static F to_f(I a) { return _mm256_cvtepi32_ps(a); }
  // Eight loads, not vgatherdps: on the CPUs we measured (docs/results.md) the gather
  // instruction took longer than the loads it replaces.
  static F gather(const float* base, I index) {
    alignas(32) int32_t k[8];
    store_i(k, index);
    return _mm256_setr_ps(base[k[0]], base[k[1]], base[k[2]], base[k[3]], base[k[4]], base[k[5]],
                          base[k[6]], base[k[7]]);
  }
  static I madd16(I a, I b) { return _mm256_madd_epi16(a, b); }
  static I mulhi16(I a, I b) { return _mm256_mulhi_epu16(a, b); }
  static I lookup8x2(const int32_t (*table)[8], F row_one, I index) {
    return as_i(select(row_one, as_f(_mm256_permutevar8x32_epi32(load_i(table[1]), index)),
                       as_f(_mm256_permutevar8x32_epi32(load_i(table[0]), index))));
  }
  // The low 32 bits of the eight words a (w[0..4)) and b (w[4..8)) in order.
  static I low_halves(I a, I b) {
    const I pairs = _mm256_castps_si256(
        _mm256_shuffle_ps(_mm256_castsi256_ps(a), _mm256_castsi256_ps(b), _MM_SHUFFLE(2, 0, 2, 0)));
    return _mm256_permute4x64_epi64(pairs, _MM_SHUFFLE(3, 1, 2, 0));  // w0 w1 w4 w5 w2 w3 w6 w7
  }
  static I low_words(const uint64_t* w) {
    return low_halves(_mm256_loadu_si256(reinterpret_cast<const I*>(w)),
                      _mm256_loadu_si256(reinterpret_cast<const I*>(w + 4)));
  }
  static I low_words(const uint64_t* w, I shift) {
    const I lo = _mm256_cvtepu32_epi64(_mm256_castsi256_si128(shift));
    const I hi = _mm256_cvtepu32_epi64(_mm256_extracti128_si256(shift, 1));
    return low_halves(_mm256_srlv_epi64(_mm256_loadu_si256(reinterpret_cast<const I*>(w)), lo),
                      _mm256_srlv_epi64(_mm256_loadu_si256(reinterpret_cast<const I*>(w + 4)), hi));
  }
  static void gather4(const float* base, I index, F (&out)[4]) {
    alignas(32) int32_t k[8];
    store_i(k, index);
    F r[4];  // lanes i (low half) and i + 4 (high half) of the records
    for (int i = 0; i < 4; ++i) {
      r[i] = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(base + k[i])),
                                  _mm_loadu_ps(base + k[i + 4]), 1);
    }
    // A 4 x 4 transpose in each half.
    const F t0 = _mm256_unpacklo_ps(r[0], r[1]), t1 = _mm256_unpackhi_ps(r[0], r[1]);
    const F t2 = _mm256_unpacklo_ps(r[2], r[3]), t3 = _mm256_unpackhi_ps(r[2], r[3]);
    out[0] = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(1, 0, 1, 0));
    out[1] = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(3, 2, 3, 2));
    out[2] = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(1, 0, 1, 0));
    out[3] = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(3, 2, 3, 2));
  }
};
PCSO_INTERNAL_AVX2_END
#endif

}  // namespace impostor::detail
