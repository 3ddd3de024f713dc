// Bilinear lookup in one pyramid level: between texel centres, zero outside the grid (the
// format pads every level above 0 with a zero border, so this only matters off the padding).
// Never reads outside the payload whatever (u, v) is, NaN included.
//
// Two forms that compute the same value bit for bit:
// - sample_bilinear(level, u, v): scalar, any encoding (a switch); for introspection and
//   the portable build;
// - lookup<Encoding>(level, uv): the query's hot path, specialised per encoding, with u and
//   v in lanes 1 and 2 of an SSE register (where the plane frame of the query leaves them).
// In both, the interior case (all four taps inside the grid, nearly every lookup) is a
// short inlined path and the border case is out of line.
#pragma once

#include <cstdint>
#include <cstring>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "asset.h"
#include "bc4.h"
#include "compiler.h"
#include "texel_decode.h"

namespace impostor::detail {

inline Bc4Grid bc4_grid(const Level& level) {
  return Bc4Grid{level.texels, level.blocks, level.stride};
}

// The raw value (see raw_texel) of texel (x, y), inside the grid.
template <uint32_t Encoding>
inline float raw_at(const Level& level, uint32_t x, uint32_t y) {
  if constexpr (Encoding == PCSO_ENCODING_BC4) {
    return static_cast<float>(bc4_texel(bc4_grid(level), x, y));
  } else {
    return raw_texel<Encoding>(level.texels, uint64_t{y} * level.stride + x);
  }
}

// Bilinear blend of the raw taps, then the encoding's scale (interpolation is linear, so the
// UNORM scale is applied once instead of per tap).
template <uint32_t Encoding>
inline float blend(float c00, float c10, float c01, float c11, float ax, float ay) {
  const float top = c00 + ax * (c10 - c00);
  const float bottom = c01 + ax * (c11 - c01);
  return (top + ay * (bottom - top)) * raw_scale<Encoding>();
}

// The lookup at continuous texel coordinates (fx, fy) when a tap may lie outside the grid.
template <uint32_t Encoding>
PCSO_INTERNAL_NOINLINE float sample_border(const Level& level, float fx, float fy) {
  // Written so that NaN fails too: no texel within reach, and no float->int conversion of an
  // out-of-range value below.
  if (!(fx > -1.0f && fx < level.width_f && fy > -1.0f && fy < level.height_f)) return 0.0f;
  // fx + 1 > 0, so truncation is floor; rounding of fx + 1 may land one past the grid, which
  // the tests below absorb.
  const int32_t ix = static_cast<int32_t>(fx + 1.0f) - 1;
  const int32_t iy = static_cast<int32_t>(fy + 1.0f) - 1;
  const float ax = fx - static_cast<float>(ix), ay = fy - static_cast<float>(iy);
  // Texels outside the grid read as 0. Indices are formed only for texels inside.
  const bool x0 = ix >= 0 && ix < level.width, x1 = ix + 1 >= 0 && ix + 1 < level.width;
  const bool y0 = iy >= 0 && iy < level.height, y1 = iy + 1 >= 0 && iy + 1 < level.height;
  auto at = [&](int32_t x, int32_t y) {
    return raw_at<Encoding>(level, static_cast<uint32_t>(x), static_cast<uint32_t>(y));
  };
  const float c00 = (x0 && y0) ? at(ix, iy) : 0.0f;
  const float c10 = (x1 && y0) ? at(ix + 1, iy) : 0.0f;
  const float c01 = (x0 && y1) ? at(ix, iy + 1) : 0.0f;
  const float c11 = (x1 && y1) ? at(ix + 1, iy + 1) : 0.0f;
  return blend<Encoding>(c00, c10, c01, c11, ax, ay);
}

template <uint32_t Encoding>
inline float sample_bilinear_as(const Level& level, float u, float v) {
  const float fx = u * level.inv_texel + level.offset_u;
  const float fy = v * level.inv_texel + level.offset_v;
  // Interior: fx in [0, width - 1) puts both columns inside, and truncation is floor (NaN
  // fails the test). Four unconditional loads.
  if (fx >= 0.0f && fx < level.last_x && fy >= 0.0f && fy < level.last_y) {
    const int32_t ix = static_cast<int32_t>(fx), iy = static_cast<int32_t>(fy);
    const float ax = fx - static_cast<float>(ix), ay = fy - static_cast<float>(iy);
    const uint32_t x = static_cast<uint32_t>(ix), y = static_cast<uint32_t>(iy);
    return blend<Encoding>(raw_at<Encoding>(level, x, y), raw_at<Encoding>(level, x + 1, y),
                           raw_at<Encoding>(level, x, y + 1), raw_at<Encoding>(level, x + 1, y + 1),
                           ax, ay);
  }
  return sample_border<Encoding>(level, fx, fy);
}

// The switch on the level's own encoding: for assets whose levels mix encodings, and for
// callers off the hot path.
inline float sample_bilinear(const Level& level, float u, float v) {
  switch (level.encoding) {
    case PCSO_ENCODING_UNORM8: return sample_bilinear_as<PCSO_ENCODING_UNORM8>(level, u, v);
    case PCSO_ENCODING_UNORM16: return sample_bilinear_as<PCSO_ENCODING_UNORM16>(level, u, v);
    case PCSO_ENCODING_HALF: return sample_bilinear_as<PCSO_ENCODING_HALF>(level, u, v);
    case PCSO_ENCODING_BC4: return sample_bilinear_as<PCSO_ENCODING_BC4>(level, u, v);
    default: return sample_bilinear_as<PCSO_ENCODING_FLOAT>(level, u, v);
  }
}

// Coverage of texel (x, y), inside the grid, whatever the level's encoding: for callers off
// the hot path (introspection, export).
inline float texel_value(const Level& level, uint32_t x, uint32_t y) {
  if (level.encoding == PCSO_ENCODING_BC4) {
    return raw_at<PCSO_ENCODING_BC4>(level, x, y) * raw_scale<PCSO_ENCODING_BC4>();
  }
  return decode_texel_any(level.encoding, level.texels, uint64_t{y} * level.stride + x);
}

// Plane coordinates as the query carries them: u and v in lanes 1 and 2 (SSE), or a pair.
#if defined(__SSE2__)
using PlanePoint = __m128;
inline float point_u(PlanePoint p) {
  return _mm_cvtss_f32(_mm_shuffle_ps(p, p, _MM_SHUFFLE(1, 1, 1, 1)));
}
inline float point_v(PlanePoint p) {
  return _mm_cvtss_f32(_mm_movehl_ps(p, p));
}
#else
struct PlanePoint {
  float u, v;
};
inline float point_u(PlanePoint p) {
  return p.u;
}
inline float point_v(PlanePoint p) {
  return p.v;
}
#endif

template <uint32_t Encoding>
constexpr uint64_t bytes_per_texel() {
  return Encoding == PCSO_ENCODING_UNORM8 ? 1 : Encoding == PCSO_ENCODING_FLOAT ? 4 : 2;
}

#if defined(__SSE2__)
inline uint32_t load_u32(const unsigned char* p) {
  uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

// Encodings whose raw taps are bytes (UNORM8's texels, BC4's palette values): a lookup's
// four fit one 32-bit word, c00, c10, c01, c11 from the lowest byte up.
template <uint32_t Encoding>
constexpr bool kByteTaps = Encoding == PCSO_ENCODING_UNORM8 || Encoding == PCSO_ENCODING_BC4;

// The four UNORM8 taps of the texel pair at `t` and the pair one row below, as such a word.
inline uint32_t unorm8_quad_bytes(const unsigned char* t, uint64_t stride) {
  return uint32_t{load_u16(t)} | uint32_t{load_u16(t + stride)} << 16;
}

// Four taps of a word in the lanes of one register, as floats.
PCSO_INTERNAL_ALWAYS_INLINE __m128 quad_from_bytes(uint32_t taps) {
  const __m128i zero = _mm_setzero_si128();
  const __m128i bytes = _mm_cvtsi32_si128(static_cast<int>(taps));
  return _mm_cvtepi32_ps(_mm_unpacklo_epi16(_mm_unpacklo_epi8(bytes, zero), zero));
}

// The four taps c00, c10, c01, c11 of the texel pair at `t` and the pair one row below, as
// raw values (see raw_texel) in the lanes of one register: one conversion for all four.
template <uint32_t Encoding>
inline __m128 load_quad(const unsigned char* t, uint64_t stride) {
  if constexpr (Encoding == PCSO_ENCODING_UNORM8) {
    return quad_from_bytes(unorm8_quad_bytes(t, stride));
  } else {
    const __m128i zero = _mm_setzero_si128();
    if constexpr (Encoding == PCSO_ENCODING_FLOAT) {
      return _mm_castsi128_ps(
          _mm_unpacklo_epi64(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(t)),
                             _mm_loadl_epi64(reinterpret_cast<const __m128i*>(t + stride))));
    } else {
      const __m128i halves = _mm_unpacklo_epi16(
          _mm_unpacklo_epi32(_mm_cvtsi32_si128(static_cast<int>(load_u32(t))),
                             _mm_cvtsi32_si128(static_cast<int>(load_u32(t + stride)))),
          zero);  // four zero-extended 16-bit words
      if constexpr (Encoding == PCSO_ENCODING_UNORM16) {
        return _mm_cvtepi32_ps(halves);
      } else {
        static_assert(Encoding == PCSO_ENCODING_HALF, "unknown encoding");
        // half_to_float, four at a time.
        const __m128i sign = _mm_slli_epi32(_mm_and_si128(halves, _mm_set1_epi32(0x8000)), 16);
        const __m128i magnitude = _mm_and_si128(halves, _mm_set1_epi32(0x7fff));
        const __m128i finite = _mm_castps_si128(
            _mm_mul_ps(_mm_castsi128_ps(_mm_slli_epi32(magnitude, 13)), _mm_set1_ps(0x1p112f)));
        const __m128i special =
            _mm_or_si128(_mm_set1_epi32(0x7f800000),
                         _mm_slli_epi32(_mm_and_si128(magnitude, _mm_set1_epi32(0x3ff)), 13));
        const __m128i is_special = _mm_cmpgt_epi32(magnitude, _mm_set1_epi32(0x7bff));
        return _mm_castsi128_ps(
            _mm_or_si128(sign, _mm_or_si128(_mm_and_si128(is_special, special),
                                            _mm_andnot_si128(is_special, finite))));
      }
    }
  }
}

// The four taps c00, c10, c01, c11 of an interior BC4 lookup whose tap is (ix, iy), raw, as
// a word of bytes (kByteTaps). Taps that share a block (all four in 9 of 16 positions) share
// its fetch and its palette: a palette per block the taps reach (one, two, or four at a
// corner), made once each. Texel (x, y)'s code is at bit 16 + 3 (4 y + x) of its block, so
// one shift of a block brings the codes of its taps 0, 3, 12 and 15 bits above the first.
PCSO_INTERNAL_ALWAYS_INLINE uint32_t bc4_quad_bytes(const Level& level, uint32_t ix, uint32_t iy) {
  const uint64_t bx = level.stride;
  const uint64_t b = uint64_t{iy / 4} * bx + ix / 4;
  const uint32_t tx = ix % 4, ty = iy % 4;
  const unsigned char* map = level.texels;
  const unsigned char* blocks = level.blocks;
  const uint64_t w00 = bc4_block(map, blocks, b);
  const Bc4Palette p00(w00);
  const uint64_t k00 = w00 >> (16 + 3 * (ty * 4 + tx));
  const uint32_t c00 = p00.of(k00);
  uint32_t c10, c01, c11;
  if (tx != 3 && ty != 3) {  // one block
    c10 = p00.of(k00 >> 3);
    c01 = p00.of(k00 >> 12);
    c11 = p00.of(k00 >> 15);
  } else if (ty != 3) {  // two side by side: c10 and c11 in the right one's column 0
    const uint64_t w10 = bc4_block(map, blocks, b + 1);
    const Bc4Palette p10(w10);
    const uint64_t k10 = w10 >> (16 + 3 * (ty * 4));
    c10 = p10.of(k10);
    c01 = p00.of(k00 >> 12);
    c11 = p10.of(k10 >> 12);
  } else if (tx != 3) {  // two one above the other: c01 and c11 in the lower one's row 0
    const uint64_t w01 = bc4_block(map, blocks, b + bx);
    const Bc4Palette p01(w01);
    const uint64_t k01 = w01 >> (16 + 3 * tx);
    c10 = p00.of(k00 >> 3);
    c01 = p01.of(k01);
    c11 = p01.of(k01 >> 3);
  } else {  // a corner: four blocks, each tap at the corner of its block nearest the others
    const uint64_t w10 = bc4_block(map, blocks, b + 1);
    const uint64_t w01 = bc4_block(map, blocks, b + bx);
    const uint64_t w11 = bc4_block(map, blocks, b + bx + 1);
    c10 = Bc4Palette(w10).at(w10, 12);
    c01 = Bc4Palette(w01).at(w01, 3);
    c11 = Bc4Palette(w11).at(w11, 0);
  }
  return c00 | c10 << 8 | c01 << 16 | c11 << 24;
}

// The same at f (as tap_address reads it), with (ax, ay) in lanes 1 and 2 of frac.
PCSO_INTERNAL_ALWAYS_INLINE __m128 load_quad_bc4(const Level& level, __m128 f, __m128& frac) {
  const __m128i i = _mm_cvttps_epi32(f);  // floor: f >= 0 in the lanes that count
  frac = _mm_sub_ps(f, _mm_cvtepi32_ps(i));
  const uint32_t ix = static_cast<uint32_t>(_mm_cvtsi128_si32(_mm_shuffle_epi32(i, 1)));
  const uint32_t iy = static_cast<uint32_t>(_mm_cvtsi128_si32(_mm_shuffle_epi32(i, 2)));
  return quad_from_bytes(bc4_quad_bytes(level, ix, iy));
}

// blend() on a quad, with ax and ay in lanes 1 and 2 of `frac`: the same operations.
template <uint32_t Encoding>
PCSO_INTERNAL_ALWAYS_INLINE float blend_quad(__m128 quad, __m128 frac) {
  const __m128 right = _mm_shuffle_ps(quad, quad, _MM_SHUFFLE(3, 3, 1, 1));  // c10 . c11 .
  const __m128 ax = _mm_shuffle_ps(frac, frac, _MM_SHUFFLE(1, 1, 1, 1));
  const __m128 rows = _mm_add_ps(quad, _mm_mul_ps(ax, _mm_sub_ps(right, quad)));  // top . bottom
  const __m128 bottom = _mm_movehl_ps(rows, rows);
  const __m128 ay = _mm_movehl_ps(frac, frac);
  const __m128 value = _mm_add_ss(rows, _mm_mul_ss(ay, _mm_sub_ss(bottom, rows)));
  return _mm_cvtss_f32(value) * raw_scale<Encoding>();
}
#endif

template <uint32_t Encoding>
inline float lookup(const Level& level, PlanePoint p);

// Encoding 0 stands for "whatever each level says": assets whose levels mix encodings.
template <>
inline float lookup<0>(const Level& level, PlanePoint p) {
  return sample_bilinear(level, point_u(p), point_v(p));
}

#if defined(__SSE2__)
// The pieces of lookup(). Continuous texel coordinates f = p * scale4 + offset4 (fx, fy in
// lanes 1 and 2, computed as in sample_bilinear_as; lanes 0 and 3 are ignored), and whether
// all four taps are inside the grid.
PCSO_INTERNAL_ALWAYS_INLINE __m128 texel_coordinates(const Level& level, PlanePoint p,
                                                     bool& interior) {
  const __m128 f = _mm_add_ps(_mm_mul_ps(p, _mm_load_ps(level.scale4)), _mm_load_ps(level.offset4));
  const __m128 inside =
      _mm_and_ps(_mm_cmpge_ps(f, _mm_setzero_ps()), _mm_cmplt_ps(f, _mm_load_ps(level.last4)));
  interior = (_mm_movemask_ps(inside) & 6) == 6;
  return f;
}

// For an interior lookup: the address of tap (ix, iy) and (ax, ay) in lanes 1 and 2 of frac.
template <uint32_t Encoding>
inline const unsigned char* tap_address(const Level& level, __m128 f, __m128& frac) {
  const __m128i i = _mm_cvttps_epi32(f);  // floor: f >= 0 in the lanes that count
  frac = _mm_sub_ps(f, _mm_cvtepi32_ps(i));
  const uint64_t ix = static_cast<uint32_t>(_mm_cvtsi128_si32(_mm_shuffle_epi32(i, 1)));
  const uint64_t iy = static_cast<uint32_t>(_mm_cvtsi128_si32(_mm_shuffle_epi32(i, 2)));
  return level.texels + (iy * level.stride + ix) * bytes_per_texel<Encoding>();
}

template <uint32_t Encoding>
inline float border_lookup(const Level& level, __m128 f) {
  return sample_border<Encoding>(level,
                                 _mm_cvtss_f32(_mm_shuffle_ps(f, f, _MM_SHUFFLE(1, 1, 1, 1))),
                                 _mm_cvtss_f32(_mm_movehl_ps(f, f)));
}
#endif

template <uint32_t Encoding>
PCSO_INTERNAL_ALWAYS_INLINE float lookup(const Level& level, PlanePoint p) {
#if defined(__SSE2__)
  bool interior;
  const __m128 f = texel_coordinates(level, p, interior);
  if (interior) {
    __m128 frac;
    if constexpr (Encoding == PCSO_ENCODING_BC4) {
      const __m128 quad = load_quad_bc4(level, f, frac);
      return blend_quad<Encoding>(quad, frac);
    } else {
      const unsigned char* t = tap_address<Encoding>(level, f, frac);
      return blend_quad<Encoding>(
          load_quad<Encoding>(t, level.stride * bytes_per_texel<Encoding>()), frac);
    }
  }
  return border_lookup<Encoding>(level, f);
#else
  return sample_bilinear_as<Encoding>(level, p.u, p.v);
#endif
}

// lookup() of two levels of one grid (a plane's coverage level and its depth level beside
// it) at the same p, into va and vb: the same values, bit for bit, with the texel
// coordinates, the interior test and the taps' position worked out once for both.
template <uint32_t Encoding>
PCSO_INTERNAL_ALWAYS_INLINE void lookup_two(const Level& a, const Level& b, PlanePoint p, float& va,
                                            float& vb) {
#if defined(__SSE2__)
  if constexpr (Encoding != 0) {
    bool interior;
    const __m128 f = texel_coordinates(a, p, interior);
    if (interior) {
      __m128 frac;
      if constexpr (Encoding == PCSO_ENCODING_BC4) {
        const __m128i i = _mm_cvttps_epi32(f);  // floor: f >= 0 in the lanes that count
        frac = _mm_sub_ps(f, _mm_cvtepi32_ps(i));
        const uint32_t ix = static_cast<uint32_t>(_mm_cvtsi128_si32(_mm_shuffle_epi32(i, 1)));
        const uint32_t iy = static_cast<uint32_t>(_mm_cvtsi128_si32(_mm_shuffle_epi32(i, 2)));
        va = blend_quad<Encoding>(quad_from_bytes(bc4_quad_bytes(a, ix, iy)), frac);
        vb = blend_quad<Encoding>(quad_from_bytes(bc4_quad_bytes(b, ix, iy)), frac);
      } else {
        const unsigned char* t = tap_address<Encoding>(a, f, frac);
        const uint64_t stride = a.stride * bytes_per_texel<Encoding>();
        va = blend_quad<Encoding>(load_quad<Encoding>(t, stride), frac);
        vb = blend_quad<Encoding>(load_quad<Encoding>(b.texels + (t - a.texels), stride), frac);
      }
      return;
    }
    va = border_lookup<Encoding>(a, f);
    vb = border_lookup<Encoding>(b, f);
    return;
  }
#endif
  va = lookup<Encoding>(a, p);
  vb = lookup<Encoding>(b, p);
}

// p moved by (du, dv) in the plane.
inline PlanePoint point_plus(PlanePoint p, float du, float dv) {
#if defined(__SSE2__)
  return _mm_add_ps(p, _mm_setr_ps(0.0f, du, dv, 0.0f));
#else
  return {p.u + du, p.v + dv};
#endif
}

#if defined(__SSE2__)
// Where the four points of a BC4 cross read (bc4_cross_window): the fractions of each point's
// first tap, and the first texel (gx, gy) of the 4 x 4 texel window their taps cover.
struct Bc4CrossWindow {
  __m128 frac[4];
  uint32_t gx, gy;
};

// Whether the four points' taps (texel coordinates f, all interior) are the usual cross of a
// 4 x 4 texel window, one texel apart; if so, where (nothing is written otherwise: a tap
// outside the grid, or rounding moving a point's texel).
inline bool bc4_cross_window(const __m128 f[4], Bc4CrossWindow& w) {
  int32_t ix[4], iy[4];
  for (int k = 0; k < 4; ++k) {
    const __m128i i = _mm_cvttps_epi32(f[k]);  // floor: f >= 0 in the lanes that count
    w.frac[k] = _mm_sub_ps(f[k], _mm_cvtepi32_ps(i));
    ix[k] = _mm_cvtsi128_si32(_mm_shuffle_epi32(i, 1));
    iy[k] = _mm_cvtsi128_si32(_mm_shuffle_epi32(i, 2));
  }
  // Points +u, -u, +v, -v: taps at x0 + 2, x0, x0 + 1, x0 + 1 and y0 + 1, y0 + 1, y0 + 2, y0.
  const int32_t x0 = ix[1], y0 = iy[3];
  if (ix[0] != x0 + 2 || ix[2] != x0 + 1 || ix[3] != x0 + 1 || iy[0] != y0 + 1 || iy[1] != y0 + 1 ||
      iy[2] != y0 + 2)
    return false;
  w.gx = static_cast<uint32_t>(x0);
  w.gy = static_cast<uint32_t>(y0);
  return true;
}

// The four lookups of a cross at `w` in `level`: each block of the window (at most 2 x 2)
// fetched and its palette made once, where four lookups would make up to 16 of each.
PCSO_INTERNAL_ALWAYS_INLINE void bc4_cross_values(const Level& level, const Bc4CrossWindow& cross,
                                                  float out[4]) {
  const uint32_t gx = cross.gx, gy = cross.gy;
  const uint64_t bx = level.stride;
  const uint64_t b = uint64_t{gy / 4} * bx + gx / 4;
  const bool right = gx % 4 != 0, down = gy % 4 != 0;  // the window reaches the next block
  uint64_t w[2][2];
  w[0][0] = bc4_block(level.texels, level.blocks, b);
  w[0][1] = right ? bc4_block(level.texels, level.blocks, b + 1) : w[0][0];
  w[1][0] = down ? bc4_block(level.texels, level.blocks, b + bx) : w[0][0];
  w[1][1] = right && down ? bc4_block(level.texels, level.blocks, b + bx + 1)
                          : (right ? w[0][1] : w[1][0]);
  const Bc4Palette palette[2][2] = {{Bc4Palette(w[0][0]), Bc4Palette(w[0][1])},
                                    {Bc4Palette(w[1][0]), Bc4Palette(w[1][1])}};
  // Window texel (x, y), x, y in [0, 4).
  const auto at = [&](uint32_t x, uint32_t y) PCSO_INTERNAL_LAMBDA_ALWAYS_INLINE {
    const uint32_t tx = gx % 4 + x, ty = gy % 4 + y;
    const uint32_t i = tx / 4, j = ty / 4;
    return palette[j][i].at(w[j][i], (ty % 4) * 4 + tx % 4);
  };
  const uint32_t cx[4] = {2, 0, 1, 1}, cy[4] = {1, 1, 2, 0};  // each point's first tap
  for (int k = 0; k < 4; ++k) {
    const uint32_t x = cx[k], y = cy[k];
    const uint32_t taps =
        at(x, y) | at(x + 1, y) << 8 | at(x, y + 1) << 16 | at(x + 1, y + 1) << 24;
    out[k] = blend_quad<PCSO_ENCODING_BC4>(quad_from_bytes(taps), cross.frac[k]);
  }
}

// lookup_cross's BC4 reads when the four points' taps are the usual cross (bc4_cross_window);
// false (nothing written) when they are not.
inline bool bc4_cross(const Level& level, const __m128 f[4], float out[4]) {
  Bc4CrossWindow w;
  if (!bc4_cross_window(f, w)) return false;
  bc4_cross_values(level, w, out);
  return true;
}
#endif

// The four points p + (h, 0), p - (h, 0), p + (0, h), p - (0, h) of a cross, as lookup_cross
// reads them in the levels of one grid: worked out once for a plane's coverage and depth.
struct CrossPoints {
  PlanePoint q[4];
#if defined(__SSE2__)
  bool window;  // BC4: the taps are a window's cross (bc4_cross_window), at `w`
  Bc4CrossWindow w;
#endif
};

template <uint32_t Encoding>
PCSO_INTERNAL_ALWAYS_INLINE CrossPoints cross_points(const Level& level, PlanePoint p, float h) {
  CrossPoints c;
  c.q[0] = point_plus(p, h, 0.0f);
  c.q[1] = point_plus(p, -h, 0.0f);
  c.q[2] = point_plus(p, 0.0f, h);
  c.q[3] = point_plus(p, 0.0f, -h);
#if defined(__SSE2__)
  c.window = false;
  if constexpr (Encoding == PCSO_ENCODING_BC4) {
    __m128 f[4];
    bool all_interior = true;
    for (int k = 0; k < 4; ++k) {
      bool interior;
      f[k] = texel_coordinates(level, c.q[k], interior);
      all_interior = all_interior && interior;
    }
    c.window = all_interior && bc4_cross_window(f, c.w);
  }
#else
  (void)level;
#endif
  return c;
}

// lookup() at the four points of `at` (cross_points of a level of this one's grid), into
// out[0..3]: the same values, bit for bit. BC4 levels read a cross one texel wide (h the
// level's texel size) from each block once (bc4_cross_values).
template <uint32_t Encoding>
PCSO_INTERNAL_ALWAYS_INLINE void lookup_cross(const Level& level, const CrossPoints& at,
                                              float out[4]) {
#if defined(__SSE2__)
  if constexpr (Encoding == PCSO_ENCODING_BC4) {
    if (at.window) return bc4_cross_values(level, at.w, out);
  }
#endif
  for (int k = 0; k < 4; ++k) out[k] = lookup<Encoding>(level, at.q[k]);
}

template <uint32_t Encoding>
PCSO_INTERNAL_ALWAYS_INLINE void lookup_cross(const Level& level, PlanePoint p, float h,
                                              float out[4]) {
  lookup_cross<Encoding>(level, cross_points<Encoding>(level, p, h), out);
}

#if defined(__SSE2__)
// lookup() split in two, for the batch query's software pipeline (query.cpp): the first
// half works out the texel address and prefetches its two rows (a border lookup, rare, is
// done at once), the second, a query later, loads and blends.
struct alignas(16) PendingLookup {
  __m128 frac;                 // (ax, ay) in lanes 1 and 2
  const unsigned char* texel;  // tap (ix, iy); nullptr when `value` holds the lookup
  uint64_t stride;             // bytes per row
  float value;
};

template <uint32_t Encoding>
inline void start_lookup(const Level& level, PlanePoint p, PendingLookup& out) {
  if constexpr (Encoding == PCSO_ENCODING_BC4) {
    // The block's address depends on the map: no address to prefetch before reading it.
    out.texel = nullptr;
    out.value = lookup<Encoding>(level, p);
  } else {
    bool interior;
    const __m128 f = texel_coordinates(level, p, interior);
    if (interior) {
      out.texel = tap_address<Encoding>(level, f, out.frac);
      out.stride = level.stride * bytes_per_texel<Encoding>();
      _mm_prefetch(reinterpret_cast<const char*>(out.texel), _MM_HINT_T0);
      _mm_prefetch(reinterpret_cast<const char*>(out.texel + out.stride), _MM_HINT_T0);
    } else {
      out.texel = nullptr;
      out.value = border_lookup<Encoding>(level, f);
    }
  }
}

template <uint32_t Encoding>
inline float finish_lookup(const PendingLookup& l) {
  if constexpr (Encoding == PCSO_ENCODING_BC4) {
    return l.value;  // start_lookup did it all
  } else {
    if (l.texel == nullptr) return l.value;
    return blend_quad<Encoding>(load_quad<Encoding>(l.texel, l.stride), l.frac);
  }
}
#endif

}  // namespace impostor::detail
