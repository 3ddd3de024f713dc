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
// lets through (bit i of the result set) cells[i] gets candidate_cell (query.h). flags and
// cells have room for lane_width(simd) entries (those past n are written, meaningless).
// Precondition: simd is IMP_SIMD_SSE2 or IMP_SIMD_AVX2 (resolved).
uint32_t classify_shafts(uint32_t simd, const imp_asset& a, const QueryParams& q,
                         const imp_shaft* shafts, uint32_t n, uint32_t* flags, uint32_t* cells);

// The batch's candidates in lanes: a block of shafts and the (shaft, candidate plane) pairs
// of their candidates, flattened into one list so that lanes run over pairs whatever the
// number of candidates of each shaft. The shafts of a single-node asset only (node 0).
struct CandidateBlock {
  static constexpr uint32_t kShafts = 64;  // shafts per block
  static constexpr uint32_t kPairs = 256;  // a shaft enters while at most kChunk pairs would
  static constexpr uint32_t kPad = 8;      // lanes past the last pair (copies of it)
  // Per pair, filled by the caller: its shaft (index into the block's shafts), its plane
  // (index into imp_asset::planes) and dn = dot(d, n).
  alignas(32) int32_t shaft[kPairs + kPad], plane[kPairs + kPad];
  alignas(32) float dn[kPairs + kPad];
  // Per pair, filled by candidate_lookups: what plane_coverage (query.cpp) would do.
  alignas(32) int32_t kind[kPairs + kPad];  // a PairKind
  alignas(
      32) int32_t lo[kPairs + kPad];  // kPairOne, kPairTwo: the (first) level, imp_asset::levels
  alignas(32) float u[kPairs + kPad], v[kPairs + kPad];  // the centre line's hit, plane coords
  alignas(32) float width[kPairs + kPad];                // kPairWide: the selecting width
  alignas(32) float blend[kPairs + kPad];  // kPairTwo: (1 - blend) lo + blend (lo + 1)
  // Per pair and lookup (0: level lo, 1: level lo + 1), the texel coordinates of
  // sampling.h's lookup: f = (fx, fy), interior (all four taps inside the grid: 1, else 0),
  // and for interior lookups tap (ix, iy) and the fractions (ax, ay). Lookup 1 is written
  // only for the lane groups where some pair blends two levels.
  alignas(32) float fx[2][kPairs + kPad], fy[2][kPairs + kPad];
  alignas(32) float ax[2][kPairs + kPad], ay[2][kPairs + kPad];
  alignas(32) int32_t ix[2][kPairs + kPad], iy[2][kPairs + kPad], interior[2][kPairs + kPad];
  // For interior lookups, the texel index iy width + ix of tap (ix, iy) (per-texel encodings:
  // the row stride is the width).
  alignas(32) int32_t texel[2][kPairs + kPad];
  // Per pair, filled by the caller after candidate_lookups, for pair_coverages: the weight of
  // the pair's plane in its shaft's mean, and per lookup either the four taps of an interior
  // lookup (c00, c10, c01, c11, as a TapForm) or, where interior is 0, the lookup's value (a
  // border lookup's; for lookup 0 of a kPairMiss or kPairWide pair, the pair's coverage,
  // with interior set to 0).
  alignas(32) float weight[kPairs + kPad];
  alignas(32) int32_t taps[2][kPairs + kPad];
  alignas(32) float quad[2][kPairs + kPad][4];
  alignas(32) uint64_t bc4_blocks[2][4][kPairs + kPad];  // [lookup][tap][pair]
  alignas(32) float value[2][kPairs + kPad];
  // Per pair, filled by pair_coverages: weight times the pair's coverage.
  alignas(32) float weighted[kPairs + kPad];
  // Per shaft, filled by the caller for shaft_answers: the sums of its pairs' weights and of
  // their `weighted` (in plane order), and its occlusion where it has no weight (culled, or
  // answered apart); then shaft_answers' visibility.
  alignas(32) float weight_sum[kShafts + kPad], weighted_sum[kShafts + kPad];
  alignas(32) float occ[kShafts + kPad], visibility[kShafts + kPad];
};

// How a block holds the taps of its interior lookups (load_quad, sampling.h): raw values
// packed one byte each in `taps` (the encodings of kByteTaps but BC4), raw values as floats in
// `quad` (the others), or, for BC4, each tap's block in `bc4_blocks` (its texel within the
// block follows from ix and iy).
enum TapForm : int32_t { kTapBytes, kTapFloats, kTapBc4 };

enum PairKind : int32_t {
  kPairMiss = 0,  // coverage 0: the centre line is parallel to the plane or meets it off [t0, t1]
  kPairOne = 1,   // the bilinear value of level lo
  kPairTwo = 2,   // the blend of levels lo and lo + 1
  kPairWide = 3,  // wider than the pyramid (wide_coverage)
};

// Can candidate_lookups take the pairs of asset `a`: its plane and level indices, scaled to
// float words of their records, and its texel indices (an asset of less than 2 GiB) fit the
// lanes' 32-bit integers.
bool candidate_lanes_fit(const imp_asset& a);

// For pairs [0, n) of `b` (n <= kPairs; lanes [n, n + kPad) copies of pair n - 1), whose
// shafts are shafts[b.shaft[i]], against the node of centre `center` whose planes' last
// level is `top`, with `by_envelope` the level selection: the
// plane hit, the selecting width and the level choice of plane_coverage (query.cpp), and
// the texel coordinates of its lookups (sampling.h), lane_width(simd) pairs at a time, each lane's
// arithmetic that of the one-shaft code in the same order (the same bits). Precondition: simd is
// IMP_SIMD_SSE2 or IMP_SIMD_AVX2, candidate_lanes_fit(a).
void candidate_lookups(uint32_t simd, const imp_asset& a, const float* center, uint32_t top,
                       bool by_envelope, const imp_shaft* shafts, CandidateBlock& b, uint32_t n);

// For pairs [0, n) of `b` after candidate_lookups, whose levels are of `encoding` (one
// pcso_encoding for the asset): the lookups of the pairs of kinds kPairOne and kPairTwo,
// staged for pair_coverages as a TapForm (an interior lookup's taps, as lookup() in
// sampling.h loads them, or for BC4 their blocks, bc4_tap_blocks in bc4.h) or, for a border
// lookup, as its value in b.value, one lookup at a time. True when a pair of another kind
// (kPairWide, kPairMiss) is left to the caller.
bool stage_lookups(uint32_t simd, const imp_asset& a, CandidateBlock& b, uint32_t n,
                   uint32_t encoding);

// For pairs [0, n) of `b`, their taps (as `form`) and values filled in: each pair's coverage
// from its lookups (the bilinear blend of sampling.h's blend_quad, times `raw_scale`, or the
// value of a lookup that is not interior; for kPairTwo, (1 - blend) lo + blend (lo + 1) as
// plane_coverage blends), times its weight, into b.weighted, lane_width(simd) pairs at a
// time with the one-shaft code's arithmetic in the same order (the same bits). BC4 taps are
// decoded in lanes to the values bc4_value gives. Precondition: simd is IMP_SIMD_SSE2 or
// IMP_SIMD_AVX2.
void pair_coverages(uint32_t simd, CandidateBlock& b, uint32_t n, float raw_scale, TapForm form);

// For shafts [0, n) of `b`: visibility = clamp01(1 - occlusion) (query.h), the occlusion
// clamp01(weighted_sum / weight_sum) where weight_sum > 0, else occ; lane_width(simd) shafts
// at a time, the one-shaft code's arithmetic. Precondition: simd is IMP_SIMD_SSE2 or
// IMP_SIMD_AVX2.
void shaft_answers(uint32_t simd, CandidateBlock& b, uint32_t n);

}  // namespace impostor::detail
