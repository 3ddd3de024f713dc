// The batch query's first step for several shafts at once (lanes.h, the kernels in
// lanes_kernels.h), with the instruction set chosen by `simd` (resolve_simd). It answers what
// the one-shaft code answers, bit for bit.
#pragma once

#include <cstdint>

#include "asset.h"
#include "query.h"

namespace impostor::detail {

// Shafts per step of a batch on path `simd`: 8 (AVX2), 4 (SSE2) or 1 (scalar).
uint32_t lane_width(uint32_t simd);

// cull_and_classify (query.h) for shafts[0, n), n <= lane_width(simd), against the box of
// `a`: flags[i] gets the flags it would set, or IMP_FLAG_CULLED, and for the shafts the cull
// lets through (bit i of the result set) cells[i] gets candidate_cell (query.h).
// Precondition: simd is IMP_SIMD_SSE2 or IMP_SIMD_AVX2 (resolved).
uint32_t classify_shafts(uint32_t simd, const imp_asset& a, const QueryParams& q,
                         const imp_shaft* shafts, uint32_t n, uint32_t* flags, uint32_t* cells);

}  // namespace impostor::detail
