// Bilinear lookup in one pyramid level: between texel centres, zero outside the grid (the
// format pads every level with a zero border, so this only matters off the padding). Never
// reads outside the payload whatever (u, v) is, NaN included.
#pragma once

#include <cstdint>

#include "asset.h"
#include "texel_decode.h"

namespace impostor::detail {

template <uint32_t Encoding>
inline float sample_bilinear_as(const Level& level, float u, float v) {
  const float fx = u * level.inv_texel + level.offset_u;
  const float fy = v * level.inv_texel + level.offset_v;
  // Written so that NaN fails too: no texel within reach, and no float->int conversion of an
  // out-of-range value below.
  if (!(fx > -1.0f && fx < level.width_f && fy > -1.0f && fy < level.height_f)) return 0.0f;
  // fx + 1 > 0, so truncation is floor; rounding of fx + 1 may land one past the grid, which
  // the border path absorbs.
  const int32_t ix = static_cast<int32_t>(fx + 1.0f) - 1;
  const int32_t iy = static_cast<int32_t>(fy + 1.0f) - 1;
  const float ax = fx - static_cast<float>(ix), ay = fy - static_cast<float>(iy);
  const unsigned char* t = level.texels;
  const uint64_t stride = static_cast<uint32_t>(level.width);
  float c00, c10, c01, c11;
  if (ix >= 0 && iy >= 0 && ix + 1 < level.width && iy + 1 < level.height) {
    // Interior, the common case: four unconditional loads.
    const uint64_t i00 = static_cast<uint64_t>(iy) * stride + static_cast<uint64_t>(ix);
    c00 = raw_texel<Encoding>(t, i00);
    c10 = raw_texel<Encoding>(t, i00 + 1);
    c01 = raw_texel<Encoding>(t, i00 + stride);
    c11 = raw_texel<Encoding>(t, i00 + stride + 1);
  } else {
    // Border: texels outside the grid read as 0. Indices are formed only for texels inside.
    const bool x0 = ix >= 0 && ix < level.width, x1 = ix + 1 >= 0 && ix + 1 < level.width;
    const bool y0 = iy >= 0 && iy < level.height, y1 = iy + 1 >= 0 && iy + 1 < level.height;
    auto at = [&](int32_t x, int32_t y) {
      return raw_texel<Encoding>(t, static_cast<uint64_t>(y) * stride + static_cast<uint64_t>(x));
    };
    c00 = (x0 && y0) ? at(ix, iy) : 0.0f;
    c10 = (x1 && y0) ? at(ix + 1, iy) : 0.0f;
    c01 = (x0 && y1) ? at(ix, iy + 1) : 0.0f;
    c11 = (x1 && y1) ? at(ix + 1, iy + 1) : 0.0f;
  }
  const float top = c00 + ax * (c10 - c00);
  const float bottom = c01 + ax * (c11 - c01);
  return (top + ay * (bottom - top)) * raw_scale<Encoding>();
}

inline float sample_bilinear(const Level& level, float u, float v) {
  switch (level.encoding) {
    case PCSO_ENCODING_UNORM8: return sample_bilinear_as<PCSO_ENCODING_UNORM8>(level, u, v);
    case PCSO_ENCODING_UNORM16: return sample_bilinear_as<PCSO_ENCODING_UNORM16>(level, u, v);
    case PCSO_ENCODING_HALF: return sample_bilinear_as<PCSO_ENCODING_HALF>(level, u, v);
    default: return sample_bilinear_as<PCSO_ENCODING_FLOAT>(level, u, v);
  }
}

}  // namespace impostor::detail
