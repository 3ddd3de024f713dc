// The candidates of a batch's block (CandidateBlock, query_lanes.h) over the lanes of a
// wrapper `L` (lanes.h), each lane one (shaft, plane) pair: plane_coverage's steps before its
// texel loads (query.cpp, sampling.h), that is the centre line's hit on the plane, the shaft's
// selecting width there, the level choice and the lookups' texel coordinates, with the plane
// frames, level radii and shaft data gathered per lane; then the lookups' texel loads
// (stage_lookups, a lookup at a time), their blends (pair_coverages) and the shafts' answers
// (shaft_answers). Included once per instruction set inside a namespace of its own that
// defines `L` (query_lanes.cpp), after lanes_kernels.h and lanes_bc4.h; hence no include guard
// and no includes, and every function inline.
//
// Every lane's arithmetic is that of the one-shaft code in the same order (hit_plane,
// selecting_width, plane_coverage), so each pair gets the same bits and the same choices.

// log2 of the size of T in floats: gathers index records by shifting a record index.
template <class T>
constexpr int record_shift() {
  static_assert(sizeof(T) % sizeof(float) == 0, "a record of whole floats");
  constexpr size_t words = sizeof(T) / sizeof(float);
  static_assert((words & (words - 1)) == 0, "a record of a power of two floats");
  int shift = 0;
  while ((size_t{1} << shift) < words) ++shift;
  return shift;
}

// The level of the one-shaft code's loops from a first guess l (plane_coverage): for the
// rare lanes whose guess is not already bracketing.
inline int32_t corrected_level(const float* radius, int32_t level0, int32_t l, int32_t top,
                               float width) {
  constexpr int kShift = record_shift<Level>();
  auto r = [&](int32_t k) { return radius[(level0 + k) << kShift]; };
  while (l > 0 && r(l) > width) --l;
  while (l < top && r(l + 1) <= width) ++l;
  return l;
}

inline void candidate_lookups(const imp_asset& a, const float* center, uint32_t top_level,
                              bool by_envelope, const imp_shaft* shafts, CandidateBlock& b,
                              uint32_t n) {
  using I = L::I;
  constexpr int kPlaneShift = record_shift<Plane>(), kLevelShift = record_shift<Level>();
  constexpr int kShaftShift = record_shift<imp_shaft>();
  const float* planes = reinterpret_cast<const float*>(a.planes.data());
  const float* levels = reinterpret_cast<const float*>(a.levels.data());
  const float* radius = levels + offsetof(Level, radius) / sizeof(float);
  auto field = [&](size_t offset, I plane_word) {
    return L::gather(planes + offset / sizeof(float), plane_word);
  };
  const float* shaft_words = reinterpret_cast<const float*>(shafts);
  static_assert(offsetof(imp_shaft, k) == offsetof(imp_shaft, r0) + sizeof(float) &&
                    offsetof(imp_shaft, c1) == offsetof(imp_shaft, c0) + sizeof(float) &&
                    offsetof(imp_shaft, c2) == offsetof(imp_shaft, c0) + 2 * sizeof(float) &&
                    offsetof(imp_shaft, c2) + 2 * sizeof(float) <= sizeof(imp_shaft),
                "imp_shaft: r0, k and c0, c1, c2, each read four floats at a time");
  // Neighbouring fields read four at a time (gather4).
  auto four = [](const float* base, size_t offset, I word, F(&out)[4]) {
    L::gather4(base + offset / sizeof(float), word, out);
  };
  static_assert(offsetof(Plane, wide_radius) == offsetof(Plane, inv_radius1) + sizeof(float),
                "Plane: inv_radius1, wide_radius");
  static_assert(offsetof(Level, offset_u) == offsetof(Level, inv_texel) + sizeof(float) &&
                    offsetof(Level, offset_v) == offsetof(Level, inv_texel) + 2 * sizeof(float) &&
                    offsetof(Level, last_x) == offsetof(Level, inv_texel) + 3 * sizeof(float),
                "Level: inv_texel, offset_u, offset_v, last_x");
  const int32_t top = static_cast<int32_t>(top_level);
  const I top_i = L::set1_i(top), zero_i = L::set1_i(0), one_i = L::set1_i(1);
  const F zero = L::zero(), one = L::set1(1.0f), all = L::as_f(L::set1_i(-1));
  for (uint32_t p = 0; p < n; p += L::kWidth) {
    const I s = L::shl_i<kShaftShift>(L::load_i(b.shaft + p));
    const I pw = L::shl_i<kPlaneShift>(L::load_i(b.plane + p));
    const F dn = L::load(b.dn + p);
    F row0[4], row1[4], row2[4];  // the rows of transpose (lanes_kernels.h)
    four(shaft_words, 0, s, row0);
    four(shaft_words, 4 * sizeof(float), s, row1);
    F oc[3];
    for (int k = 0; k < 3; ++k) oc[k] = L::sub(row0[k], L::set1(center[k]));  // ShaftFrame
    const F d[3] = {row0[3], row1[0], row1[1]};
    F frame[3][4];  // frame[row][column] of each lane's plane
    for (int row = 0; row < 3; ++row) {
      four(planes, offsetof(Plane, frame) + 4 * row * sizeof(float), pw, frame[row]);
    }
    // hit_plane: t = -dot(oc, n) / dn, inside [t0, t1], off a plane the line is parallel to.
    const F on = L::add(L::add(L::mul(frame[0][0], oc[0]), L::mul(frame[1][0], oc[1])),
                        L::mul(frame[2][0], oc[2]));
    const F t = L::div(L::neg(on), dn);
    const F met =
        L::and_(L::ge(L::abs(dn), L::set1(1e-8f)), L::and_(L::ge(t, row1[2]), L::le(t, row1[3])));
    // The read point (hit_plane): the centre line's point nearest the centre, t_near.
    const F t_near =
        L::neg(L::add(L::add(L::mul(oc[0], d[0]), L::mul(oc[1], d[1])), L::mul(oc[2], d[2])));
    F x[3];
    for (int k = 0; k < 3; ++k) x[k] = L::add(oc[k], L::mul(t_near, d[k]));
    const F u = L::add(L::add(L::mul(frame[0][1], x[0]), L::mul(frame[1][1], x[1])),
                       L::mul(frame[2][1], x[2]));
    const F v = L::add(L::add(L::mul(frame[0][2], x[0]), L::mul(frame[1][2], x[1])),
                       L::mul(frame[2][2], x[2]));
    // selecting_width: (r0, k) or (c0, c1, c2).
    four(shaft_words, by_envelope ? offsetof(imp_shaft, r0) : offsetof(imp_shaft, c0), s, row2);
    F width;
    if (by_envelope) {
      width = L::add(row2[0], L::mul(row2[1], t));
    } else {
      const F w2 = L::add(row2[0], L::mul(t, L::add(row2[1], L::mul(t, row2[2]))));
      width = L::select(L::gt(w2, zero), L::sqrt(w2), zero);
    }
    const F positive = L::gt(width, zero);
    const I level0 = L::as_i(field(offsetof(Plane, first_level), pw));  // bits of a uint32
    // Level 0 alone where the width is not positive (every pair of a batch of rays: the
    // level choice is skipped), as plane_coverage answers.
    I l = zero_i;
    F wide = zero, blend = zero, two = zero;
    if (L::bits(positive) != 0) {
      F radii[4];  // inv_radius1, wide_radius, ...
      four(planes, offsetof(Plane, inv_radius1), pw, radii);
      wide = L::and_(positive, L::gt(width, radii[1]));
      // The level guess from the exponent of width / R_1; 0 where the width is not positive
      // (level 0 answers: ratio <= 0 or NaN).
      const F ratio = L::mul(width, radii[0]);
      const I guess = L::sub_i(L::shr_i<23>(L::as_i(ratio)), L::set1_i(126));
      const F capped = L::select(L::lt_i(guess, top_i), L::as_f(guess), L::as_f(top_i));
      l = L::as_i(L::select(L::ge(ratio, one), capped, L::as_f(zero_i)));
      // The guess stands when it brackets the width (the loops of the one-shaft code would not
      // move it): radius(l) <= width or l = 0, and radius(l + 1) > width or l = top.
      auto radius_at = [&](I level) { return L::gather(radius, L::shl_i<kLevelShift>(level)); };
      F at_top = L::eq_i(l, top_i);
      F r_lo = radius_at(L::add_i(level0, l));
      F r_hi = radius_at(
          L::add_i(level0, L::as_i(L::select(at_top, L::as_f(l), L::as_f(L::add_i(l, one_i))))));
      const F ok = L::and_(L::or_(L::eq_i(l, zero_i), L::le(r_lo, width)),
                           L::or_(at_top, L::gt(r_hi, width)));
      const uint32_t chosen = L::bits(met) & L::bits(positive) & ~L::bits(wide);
      if (const uint32_t moved = chosen & ~L::bits(ok); moved != 0) {
        alignas(32) int32_t chosen_levels[L::kWidth];
        alignas(32) float widths[L::kWidth];
        L::store_i(chosen_levels, l);
        L::store(widths, width);
        for (uint32_t lanes = moved; lanes != 0; lanes &= lanes - 1) {
          const uint32_t i = lowest_bit(lanes);
          const int32_t first = static_cast<int32_t>(a.planes[b.plane[p + i]].first_level);
          chosen_levels[i] = corrected_level(radius, first, chosen_levels[i], top, widths[i]);
        }
        l = L::load_i(chosen_levels);
        at_top = L::eq_i(l, top_i);
        r_lo = radius_at(L::add_i(level0, l));
        r_hi = radius_at(
            L::add_i(level0, L::as_i(L::select(at_top, L::as_f(l), L::as_f(L::add_i(l, one_i))))));
      }
      // Level l alone at the top or below the first radius step, else the blend of l and l + 1.
      blend = L::div(L::sub(width, r_lo), L::sub(r_hi, r_lo));
      two = L::and_(positive, L::select(L::or_(at_top, L::le(blend, zero)), zero, all));
    }
    F kind = L::select(two, L::as_f(L::set1_i(kPairTwo)), L::as_f(L::set1_i(kPairOne)));
    kind = L::select(wide, L::as_f(L::set1_i(kPairWide)), kind);
    kind = L::select(met, kind, L::as_f(L::set1_i(kPairMiss)));
    L::store_i(b.kind + p, L::as_i(kind));
    L::store_i(b.lo + p, L::add_i(level0, l));
    L::store(b.u + p, u);
    L::store(b.v + p, v);
    L::store(b.width + p, width);
    L::store(b.blend + p, blend);
    // The lookups' texel coordinates (texel_coordinates, tap_address): level lo, and lo + 1
    // where the pair blends two (lo again elsewhere, so that every index is a level's).
    const I lo = L::add_i(level0, l);
    const I hi = L::as_i(L::select(two, L::as_f(L::add_i(lo, one_i)), L::as_f(lo)));
    const int lookups = L::bits(two) != 0 ? 2 : 1;
    for (int k = 0; k < lookups; ++k) {
      const I word = L::shl_i<kLevelShift>(k == 0 ? lo : hi);
      F mapping[4];  // inv_texel, offset_u, offset_v, last_x
      four(levels, offsetof(Level, inv_texel), word, mapping);
      const F last_y = L::gather(levels + offsetof(Level, last_y) / sizeof(float), word);
      const F fx = L::add(L::mul(u, mapping[0]), mapping[1]);
      const F fy = L::add(L::mul(v, mapping[0]), mapping[2]);
      const F inside = L::and_(L::and_(L::ge(fx, zero), L::lt(fx, mapping[3])),
                               L::and_(L::ge(fy, zero), L::lt(fy, last_y)));
      const I ix = L::trunc_i(fx), iy = L::trunc_i(fy);  // floor where inside
      L::store(b.fx[k] + p, fx);
      L::store(b.fy[k] + p, fy);
      L::store_i(b.ix[k] + p, ix);
      L::store_i(b.iy[k] + p, iy);
      // width = last_x + 1 exactly (at most 2^24)
      const I columns = L::trunc_i(L::add(mapping[3], one));
      L::store_i(b.texel[k] + p, L::add_i(L::mullo_i(iy, columns), ix));
      L::store(b.ax[k] + p, L::sub(fx, L::to_f(ix)));
      L::store(b.ay[k] + p, L::sub(fy, L::to_f(iy)));
      L::store_i(b.interior[k] + p, L::as_i(L::and_(inside, L::as_f(one_i))));
    }
  }
}

// stage_lookups (query_lanes.h): the loads of lookup() (sampling.h) at the texel coordinates
// that candidate_lookups found, up to the blend.
template <uint32_t Encoding>
inline bool stage_lookups(const imp_asset& a, CandidateBlock& b, uint32_t n) {
  const Level* levels = a.levels.data();
  const auto stage = [&](const Level& level, int k, uint32_t p) {
    if (b.interior[k][p] == 0) {
      b.value[k][p] = sample_border<Encoding>(level, b.fx[k][p], b.fy[k][p]);
      return;
    }
    if constexpr (Encoding == PCSO_ENCODING_BC4) {
      bc4_tap_blocks<L::kPopcount>(level.texels, level.blocks, level.stride,
                                   static_cast<uint32_t>(b.ix[k][p]),
                                   static_cast<uint32_t>(b.iy[k][p]), &b.bc4_blocks[k][0][p],
                                   CandidateBlock::kPairs + CandidateBlock::kPad);
    } else {
      constexpr uint64_t kBytes = bytes_per_texel<Encoding>();
      const unsigned char* t =
          level.texels + uint64_t{static_cast<uint32_t>(b.texel[k][p])} * kBytes;
      if constexpr (Encoding == PCSO_ENCODING_UNORM8) {
        b.taps[k][p] = static_cast<int32_t>(unorm8_quad_bytes(t, level.stride));
      } else {
        _mm_store_ps(b.quad[k][p], load_quad<Encoding>(t, level.stride * kBytes));
      }
    }
  };
  bool others = false;
  for (uint32_t p = 0; p < n; ++p) {
    const int32_t kind = b.kind[p];
    if (kind != kPairOne && kind != kPairTwo) {
      others = true;
      continue;
    }
    const Level* level = &levels[b.lo[p]];
    stage(level[0], 0, p);
    if (kind == kPairTwo) stage(level[1], 1, p);
  }
  return others;
}

// pair_coverages (query_lanes.h): lookup k of the pairs [p, p + kWidth) from their taps
// (as kForm holds them), as blend_quad (sampling.h) blends them, or their value where they
// are not interior.
template <TapForm kForm>
PCSO_INTERNAL_ALWAYS_INLINE F pair_lookups(const CandidateBlock& b, int k, uint32_t p, L::I rows,
                                           F scale) {
  F c[4];  // c00, c10, c01, c11
  if constexpr (kForm == kTapBc4) {
    bc4_taps(b.bc4_blocks[k], p, L::load_i(b.ix[k] + p), L::load_i(b.iy[k] + p), c);
  } else if constexpr (kForm == kTapBytes) {
    const L::I taps = L::load_i(b.taps[k] + p);
    const F byte = L::as_f(L::set1_i(0xff));
    c[0] = L::to_f(L::as_i(L::and_(L::as_f(taps), byte)));
    c[1] = L::to_f(L::as_i(L::and_(L::as_f(L::shr_i<8>(taps)), byte)));
    c[2] = L::to_f(L::as_i(L::and_(L::as_f(L::shr_i<16>(taps)), byte)));
    c[3] = L::to_f(L::shr_i<24>(taps));
  } else {
    L::gather4(b.quad[k][p], rows, c);
  }
  const F ax = L::load(b.ax[k] + p), ay = L::load(b.ay[k] + p);
  const F top = L::add(c[0], L::mul(ax, L::sub(c[1], c[0])));
  const F bottom = L::add(c[2], L::mul(ax, L::sub(c[3], c[2])));
  const F value = L::mul(L::add(top, L::mul(ay, L::sub(bottom, top))), scale);
  const F interior = L::eq_i(L::load_i(b.interior[k] + p), L::set1_i(1));
  return L::select(interior, value, L::load(b.value[k] + p));
}

template <TapForm kForm>
inline void pair_coverages(CandidateBlock& b, uint32_t n, float raw_scale) {
  alignas(32) int32_t quads[L::kWidth];  // lane i reads the quad of pair p + i
  for (uint32_t i = 0; i < L::kWidth; ++i) quads[i] = static_cast<int32_t>(4 * i);
  const L::I rows = L::load_i(quads);
  const F scale = L::set1(raw_scale);
  const L::I two_i = L::set1_i(kPairTwo);
  for (uint32_t p = 0; p < n; p += L::kWidth) {
    F c = pair_lookups<kForm>(b, 0, p, rows, scale);
    // Lookup 1 was made only for the lane groups where some pair blends two levels.
    if (const F two = L::eq_i(L::load_i(b.kind + p), two_i); L::bits(two) != 0) {
      const F hi = pair_lookups<kForm>(b, 1, p, rows, scale);
      c = L::select(two, L::add(c, L::mul(L::load(b.blend + p), L::sub(hi, c))), c);
    }
    L::store(b.weighted + p, L::mul(L::load(b.weight + p), c));
  }
}

// shaft_answers (query_lanes.h); clamp01 as min(max(x, 0), 1) with maxps's NaN rule (NaN ->
// 0), as query.h's SSE form.
inline void shaft_answers(CandidateBlock& b, uint32_t n) {
  const F zero = L::zero(), one = L::set1(1.0f);
  auto clamp01 = [&](F x) { return L::min(L::max(x, zero), one); };
  for (uint32_t i = 0; i < n; i += L::kWidth) {
    const F sum = L::load(b.weight_sum + i);
    const F mean = clamp01(L::div(L::load(b.weighted_sum + i), sum));
    const F occ = L::select(L::gt(sum, zero), mean, L::load(b.occ + i));
    L::store(b.visibility + i, clamp01(L::sub(one, occ)));
  }
}
