// The box tests of queries over the lanes of a wrapper `L` (lanes.h): each lane one (box,
// shaft) pair, either several shafts against one box (a batch against one asset) or one
// shaft against several boxes (a scene node's children, a scene leaf's instances). Included
// once per instruction set inside a namespace of its own that defines `L` (query_lanes.cpp
// for the batch's copies, scene.cpp for the SSE2 one it inlines); hence no include guard and
// no includes, and every function inline.
//
// Every step is the arithmetic of the one-shaft SSE code (cull_box, endpoint_inside in
// query.h) in the same order, so each lane gets the same bits and the same answers.

using F = L::F;

// One side of the pairs in lanes: a value per lane, or one value in every lane. inv = 1 / d.
struct LaneShafts {
  F o[3], d[3], inv[3], t0, t1, r0, k;
};
struct LaneBoxes {
  F lo[3], hi[3], center[3];
};

// Every lane the shaft `s`.
PCSO_INTERNAL_ALWAYS_INLINE LaneShafts broadcast(const imp_shaft& s) {
  LaneShafts out;
  for (int k = 0; k < 3; ++k) {
    out.o[k] = L::set1(s.origin[k]);
    out.d[k] = L::set1(s.dir[k]);
    out.inv[k] = L::div(L::set1(1.0f), out.d[k]);
  }
  out.t0 = L::set1(s.t0);
  out.t1 = L::set1(s.t1);
  out.r0 = L::set1(s.r0);
  out.k = L::set1(s.k);
  return out;
}

// Lane i shaft shafts[i] for i < n, shafts[0] past it (lanes the caller masks off): each
// field gathered from the shafts' own records (16 floats each).
PCSO_INTERNAL_ALWAYS_INLINE LaneShafts transpose(const imp_shaft* shafts, uint32_t n) {
  static_assert(sizeof(imp_shaft) == 16 * sizeof(float), "imp_shaft is 16 packed floats");
  alignas(32) int32_t lane[L::kWidth];
  for (uint32_t i = 0; i < L::kWidth; ++i) lane[i] = static_cast<int32_t>(i < n ? i : 0) << 4;
  const L::I index = L::load_i(lane);
  const float* words = reinterpret_cast<const float*>(shafts);
  // Rows (o0, o1, o2, d0), (d1, d2, t0, t1), (r0, k, c0, c1) of the records.
  static_assert(offsetof(imp_shaft, dir) == 3 * sizeof(float) &&
                    offsetof(imp_shaft, t0) == 6 * sizeof(float) &&
                    offsetof(imp_shaft, t1) == 7 * sizeof(float) &&
                    offsetof(imp_shaft, k) == 9 * sizeof(float) &&
                    offsetof(imp_shaft, c0) == 10 * sizeof(float) &&
                    offsetof(imp_shaft, c1) == 11 * sizeof(float),
                "imp_shaft's fields in the order these rows");
  F row[3][4];
  for (int r = 0; r < 3; ++r) L::gather4(words + 4 * r, index, row[r]);
  LaneShafts out;
  const F d[3] = {row[0][3], row[1][0], row[1][1]};
  for (int k = 0; k < 3; ++k) {
    out.o[k] = row[0][k];
    out.d[k] = d[k];
    out.inv[k] = L::div(L::set1(1.0f), out.d[k]);
  }
  out.t0 = row[1][2];
  out.t1 = row[1][3];
  out.r0 = row[2][0];
  out.k = row[2][1];
  return out;
}

// Lanes whose direction has a zero component (no slab on that axis): the one-shaft
// fallback (cull_box_parallel) answers them.
PCSO_INTERNAL_ALWAYS_INLINE uint32_t axis_parallel_lanes(const LaneShafts& s) {
  const F z = L::zero();
  return L::bits(L::or_(L::or_(L::eq(s.d[0], z), L::eq(s.d[1], z)), L::eq(s.d[2], z)));
}

// The slab test of cull_box: bit i set when lane i's centre line meets its box [lo, hi]
// grown by `grow` on every side within [t0, t1]. Meaningless for axis_parallel_lanes().
PCSO_INTERNAL_ALWAYS_INLINE uint32_t slabs_met(const F (&lo)[3], const F (&hi)[3], F grow,
                                               const LaneShafts& s) {
  F enter = L::zero(), exit = L::zero();
  for (int i = 0; i < 3; ++i) {
    const F ta = L::mul(L::sub(L::sub(lo[i], grow), s.o[i]), s.inv[i]);
    const F tb = L::mul(L::sub(L::add(hi[i], grow), s.o[i]), s.inv[i]);
    const F t_min = L::min(ta, tb), t_max = L::max(tb, ta);
    enter = i == 0 ? t_min : L::max(enter, t_min);
    exit = i == 0 ? t_max : L::min(exit, t_max);
  }
  return L::bits(L::le(L::max(enter, s.t0), L::min(exit, s.t1)));
}

// The envelope radius r(t) at the clamped projection t of the point p onto the centre line.
PCSO_INTERNAL_ALWAYS_INLINE F radius_at(const F (&p)[3], const LaneShafts& s) {
  F t = L::mul(L::sub(p[0], s.o[0]), s.d[0]);  // ((x + y) + z)
  t = L::add(t, L::mul(L::sub(p[1], s.o[1]), s.d[1]));
  t = L::add(t, L::mul(L::sub(p[2], s.o[2]), s.d[2]));
  t = L::min(L::max(t, s.t0), s.t1);
  return L::add(s.r0, L::mul(s.k, t));
}

// cull_box in lanes: the box grown by max(2 r at the centre's projection, r at the widest
// corner's), at least 0 (widest_corner, query.h: hi[i] where (d[i] > 0) xor (k < 0)).
PCSO_INTERNAL_ALWAYS_INLINE uint32_t cull_lanes(const LaneBoxes& b, const LaneShafts& s) {
  const F z = L::zero(), narrows = L::lt(s.k, z);
  F wide[3];
  for (int i = 0; i < 3; ++i)
    wide[i] = L::select(L::xor_(L::gt(s.d[i], z), narrows), b.hi[i], b.lo[i]);
  const F r_center = radius_at(b.center, s), r_wide = radius_at(wide, s);
  return slabs_met(b.lo, b.hi, L::max(L::max(r_wide, L::add(r_center, r_center)), z), s);
}

// The scene's node test (scene.cpp explains it): the slab test on a box grown by 2 max r
// over the box's extreme projections onto the centre line, so that it passes whenever
// cull_lanes passes for a box inside it. The caller knows, per axis, which side of the boxes
// holds the extreme projection where r is largest (widest_corner, query.h). The largest r over
// the box is then r at that one clamped projection, exactly: float rounding is monotone, so
// one projection gives the bits of testing both extremes.
PCSO_INTERNAL_ALWAYS_INLINE uint32_t boxes_reached_at(const F (&lo)[3], const F (&hi)[3],
                                                      const F (&wide)[3], const LaneShafts& s) {
  const F r = radius_at(wide, s);
  return slabs_met(lo, hi, L::max(L::add(r, r), L::zero()), s);
}

// endpoint_inside in lanes: bit i set when an end of lane i's shaft (its ball of radius
// r(t)) reaches into its box grown by `margin`.
PCSO_INTERNAL_ALWAYS_INLINE uint32_t endpoint_inside_lanes(const LaneBoxes& b, const LaneShafts& s,
                                                           F margin) {
  uint32_t inside = 0;
  for (const F& t : {s.t0, s.t1}) {
    const F grow = L::add(L::max(L::add(s.r0, L::mul(s.k, t)), L::zero()), margin);
    F in = L::zero();
    for (int i = 0; i < 3; ++i) {
      const F x = L::add(s.o[i], L::mul(t, s.d[i]));
      const F axis = L::and_(L::ge(x, L::sub(b.lo[i], grow)), L::le(x, L::add(b.hi[i], grow)));
      in = i == 0 ? axis : L::and_(in, axis);
    }
    inside |= L::bits(in);
  }
  return inside;
}

// candidate_cell (query.h) in lanes: cells[i] for lanes [0, kWidth).
PCSO_INTERNAL_ALWAYS_INLINE void candidate_cells(const imp_asset& a, const QueryParams& q,
                                                 const LaneShafts& s, uint32_t* cells) {
  const CandidateTable& t = a.candidates;
  static_assert(kEveryPlane == 0xffffffffu, "-1 in a lane");
  if (!q.auto_threshold || t.side == 0) {
    for (uint32_t i = 0; i < L::kWidth; ++i) cells[i] = kEveryPlane;
    return;
  }
  const F x = s.d[0], y = s.d[1], z = s.d[2];
  const F too_long = L::gt(L::add(L::add(L::mul(x, x), L::mul(y, y)), L::mul(z, z)),
                           L::set1(kCandidateMaxLength2));
  const F ax = L::abs(x), ay = L::abs(y), az = L::abs(z);
  // Faces 0, 1, 2 take (major, a1, a2) = (x, y, z), (y, z, x), (z, x, y).
  const F x_major = L::and_(L::ge(ax, ay), L::ge(ax, az)), y_major = L::ge(ay, az);
  const F major = L::select(x_major, x, L::select(y_major, y, z));
  const F a1 = L::select(x_major, y, L::select(y_major, z, x));
  const F a2 = L::select(x_major, z, L::select(y_major, x, y));
  const F inv = L::div(L::set1(1.0f), major), one = L::set1(1.0f), half = L::set1(t.half_side);
  const F fu = L::mul(L::add(L::mul(a1, inv), one), half);
  const F fv = L::mul(L::add(L::mul(a2, inv), one), half);
  // table_cell in lanes: the clamp to [0, last] is min(max(f, 0), last) with maxps's NaN rule
  // (NaN -> 0), and the cell (face side + row) side + column is exact in float (tables have
  // 3 side^2 cells, side at most 32: asset_validate.cpp).
  const F last = L::set1(t.last), side = L::set1(static_cast<float>(t.side));
  const F column = L::to_f(L::trunc_i(L::min(L::max(fu, L::zero()), last)));
  const F row = L::to_f(L::trunc_i(L::min(L::max(fv, L::zero()), last)));
  // candidate_cell's face, without a branch: 0 when x is the largest, else 1 or 2.
  const F face = L::select(x_major, L::zero(), L::select(y_major, one, L::set1(2.0f)));
  const L::I cell = L::trunc_i(L::add(L::mul(L::add(L::mul(face, side), row), side), column));
  // -1: kEveryPlane
  L::store_i(reinterpret_cast<int32_t*>(cells),
             L::as_i(L::select(too_long, L::as_f(L::set1_i(-1)), L::as_f(cell))));
}

// cull_and_classify (query.h) for shafts[0, n), n <= kWidth, against the box of `a`:
// flags[i] gets IMP_FLAG_ENDPOINT_INSIDE and IMP_FLAG_SHORT_SHAFT as it would, or
// IMP_FLAG_CULLED, and cells[i] the shaft's candidate_cell; bit i of the result is set for
// the shafts the cull lets through. Both arrays hold kWidth entries (past n: meaningless).
inline uint32_t classify_shafts(const imp_asset& a, const QueryParams& q, const imp_shaft* shafts,
                                uint32_t n, uint32_t* flags, uint32_t* cells) {
  const LaneShafts s = transpose(shafts, n);
  LaneBoxes b;
  for (int k = 0; k < 3; ++k) {
    b.lo[k] = L::set1(a.box.lo[k]);
    b.hi[k] = L::set1(a.box.hi[k]);
    b.center[k] = L::set1(a.box.center[k]);
  }
  const uint32_t lanes = n < L::kWidth ? (1u << n) - 1u : (1u << L::kWidth) - 1u;
  uint32_t met = cull_lanes(b, s);
  for (uint32_t parallel = axis_parallel_lanes(s) & lanes; parallel != 0;
       parallel &= parallel - 1) {
    const uint32_t i = lowest_bit(parallel);
    const uint32_t bit = 1u << i;
    met = cull_box_parallel(a.box, shafts[i]) == kMet ? met | bit : met & ~bit;
  }
  met &= lanes;
  const uint32_t inside = endpoint_inside_lanes(b, s, L::set1(a.contact_margin));
  const uint32_t short_shaft = L::bits(L::lt(L::sub(s.t1, s.t0), L::set1(a.diagonal)));
  // The flags in lanes: lane i of lanes_of(bits) is set when bit i is.
  alignas(32) int32_t bit[L::kWidth];
  for (uint32_t i = 0; i < L::kWidth; ++i) bit[i] = static_cast<int32_t>(1u << i);
  const L::I lane_bit = L::load_i(bit);
  auto lanes_of = [&](uint32_t bits) {
    return L::eq_i(
        L::as_i(L::and_(L::as_f(L::set1_i(static_cast<int32_t>(bits))), L::as_f(lane_bit))),
        lane_bit);
  };
  auto flag = [&](uint32_t f) { return L::as_f(L::set1_i(static_cast<int32_t>(f))); };
  const F regime = L::or_(L::and_(lanes_of(inside), flag(IMP_FLAG_ENDPOINT_INSIDE)),
                          L::and_(lanes_of(short_shaft), flag(IMP_FLAG_SHORT_SHAFT)));
  L::store_i(reinterpret_cast<int32_t*>(flags),
             L::as_i(L::select(lanes_of(met), regime, flag(IMP_FLAG_CULLED))));
  if (met != 0) candidate_cells(a, q, s, cells);
  return met;
}

// cull_box of one shaft (broadcast) against the kWidth boxes lo[axis][i], hi[axis][i], with
// centres halfway (Box4::center's rounding): bit i set when box i is met. Precondition: no
// axis_parallel_lanes(s).
PCSO_INTERNAL_ALWAYS_INLINE uint32_t cull_boxes(const float (&lo)[3][L::kWidth],
                                                const float (&hi)[3][L::kWidth],
                                                const LaneShafts& s) {
  LaneBoxes b;
  const F half = L::set1(0.5f);
  for (int k = 0; k < 3; ++k) {
    b.lo[k] = L::load(lo[k]);
    b.hi[k] = L::load(hi[k]);
    b.center[k] = L::mul(half, L::add(b.lo[k], b.hi[k]));
  }
  return cull_lanes(b, s);
}
