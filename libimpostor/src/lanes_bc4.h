// BC4 taps decoded over the lanes of a wrapper `L` (lanes.h), each lane one bilinear lookup:
// a tap's code taken from its block's word, and its palette value, with the arithmetic of
// bc4_value (bc4.h), so that each lane gets the value bc4_value gives. Included once per
// instruction set inside a namespace of its own that defines `L` (query_lanes.cpp), after
// lanes_kernels.h; hence no include guard and no includes, and every function inline.

// bc4_value of the taps whose block words have low halves `low` (e0 in bits 0-7, e1 in
// 8-15) and whose codes are `code` (0-7), as bc4_palette computes a palette entry: the
// mode's weights of e0 and e1 for the code (kBc4LaneWeights; the first mode's codes 6 and 7
// have weights 0), (w0 e0 + w1 e1) x reciprocal >> 16, and code 7 of the first mode for 255
// (its constant's part: 1275 x 13108 >> 16).
PCSO_INTERNAL_ALWAYS_INLINE L::I bc4_values(L::I low, L::I code) {
  using I = L::I;
  const F byte = L::as_f(L::set1_i(0xff));
  const I e0 = L::as_i(L::and_(L::as_f(low), byte));
  const I e1 = L::as_i(L::and_(L::as_f(L::shr_i<8>(low)), byte));
  const F seven = L::lt_i(e1, e0);  // e0 > e1: six interpolants, mode 1
  I weights;
  if constexpr (L::kPermute) {
    weights = L::lookup8x2(kBc4LaneWeights, seven, code);
  } else {  // (a load per lane costs more) bc4_value's weight j of e1 out of the mode's steps
    const I steps = L::add_i(L::set1_i(5), L::as_i(L::and_(seven, L::as_f(L::set1_i(2)))));
    // code 0 -> 0, 1 -> steps, c >= 2 -> c - 1, clamped to steps (a true comparison is -1)
    const I weight =
        L::add_i(L::sub_i(L::sub_i(code, L::set1_i(1)), L::as_i(L::eq_i(code, L::set1_i(0)))),
                 L::as_i(L::and_(L::eq_i(code, L::set1_i(1)), L::as_f(steps))));
    const I j = L::add_i(weight, L::as_i(L::lt_i(steps, weight)));
    const F extreme = L::select(seven, L::zero(), L::lt_i(L::set1_i(5), code));  // weights 0
    weights = L::as_i(L::select(extreme, L::zero(),  // (steps - j) | j << 16
                                L::as_f(L::add_i(L::sub_i(steps, j), L::shl_i<16>(j)))));
  }
  const I numerator = L::madd16(weights, L::add_i(e0, L::shl_i<16>(e1)));  // < 2^11
  const I reciprocal = L::as_i(L::select(seven, L::as_f(L::set1_i(kBc4PaletteTerms[1][3][0])),
                                         L::as_f(L::set1_i(kBc4PaletteTerms[0][3][0]))));
  const F white = L::select(seven, L::zero(), L::and_(L::eq_i(code, L::set1_i(7)), byte));
  return L::as_i(L::or_(L::as_f(L::mulhi16(numerator, reciprocal)), white));
}

// The four taps c00, c10, c01, c11 of the bilinear lookups of lanes [p, p + kWidth), raw
// (0-255, as floats), from their blocks (blocks[tap][p + i], bc4_tap_blocks in bc4.h) and
// their first tap (ix, iy): tap (x, y) is texel (y % 4) 4 + x % 4 of its block, whose code
// is at bit 16 + 3 texel.
PCSO_INTERNAL_ALWAYS_INLINE void bc4_taps(
    const uint64_t (*blocks)[CandidateBlock::kPairs + CandidateBlock::kPad], uint32_t p, L::I ix,
    L::I iy, F (&c)[4]) {
  using I = L::I;
  const I three = L::set1_i(3);
  const I tx = L::as_i(L::and_(L::as_f(ix), L::as_f(three)));
  const I ty = L::as_i(L::and_(L::as_f(iy), L::as_f(three)));
  const I tx1 = L::as_i(L::and_(L::as_f(L::add_i(tx, L::set1_i(1))), L::as_f(three)));
  const I ty1 = L::as_i(L::and_(L::as_f(L::add_i(ty, L::set1_i(1))), L::as_f(three)));
  const I row[2] = {L::shl_i<2>(ty), L::shl_i<2>(ty1)};
  const I column[2] = {tx, tx1};
  for (int tap = 0; tap < 4; ++tap) {
    const I texel = L::add_i(row[tap / 2], column[tap % 2]);
    const I shift = L::add_i(L::add_i(texel, L::shl_i<1>(texel)), L::set1_i(16));
    const uint64_t* words = blocks[tap] + p;
    const I code = L::as_i(L::and_(L::as_f(L::low_words(words, shift)), L::as_f(L::set1_i(7))));
    c[tap] = L::to_f(bc4_values(L::low_words(words), code));
  }
}
