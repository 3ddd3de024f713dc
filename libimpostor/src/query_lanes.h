// The query's steps for several shafts, or several boxes, at once (lanes.h, the kernels in
// lanes_kernels.h): the entry points that the batch query and the scene's leaves call, with
// the instruction set chosen by `simd` (resolve_simd). Each answers what the one-shaft code
// answers, bit for bit.
#pragma once

#include <cstdint>

#include "asset.h"

namespace impostor::detail {

// Shafts per step of a batch on path `simd`: 8 (AVX2), 4 (SSE2) or 1 (scalar).
uint32_t lane_width(uint32_t simd);

// cull_and_classify (query.h) for shafts[0, n), n <= lane_width(simd), against the box of
// `a`: flags[i] gets the flags it would set, or IMP_FLAG_CULLED; bit i of the result is set
// for the shafts the cull lets through. Precondition: simd is IMP_SIMD_SSE2 or
// IMP_SIMD_AVX2 (resolved).
uint32_t classify_shafts(uint32_t simd, const imp_asset& a, const imp_shaft* shafts, uint32_t n,
                         uint32_t* flags);

// cull_box of `s` against four boxes lo[axis][i], hi[axis][i] (centres halfway, as Box4's):
// bit i set when box i is met.
uint32_t cull_boxes4(const float (&lo)[3][4], const float (&hi)[3][4], const imp_shaft& s);

}  // namespace impostor::detail
