// Texel decoding for every pcso_encoding. Payloads come from an mmap or from caller memory
// with no alignment promise, so every multi-byte load goes through memcpy (a plain load on
// the targets we build for).
#pragma once

#include <cstdint>
#include <cstring>

#include "pcso_format.h"

namespace impostor::detail {

inline float bits_to_float(uint32_t bits) {
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

inline uint32_t float_to_bits(float f) {
  uint32_t bits;
  std::memcpy(&bits, &f, 4);
  return bits;
}

// binary16 -> binary32, exact for every input, without a branch on the hot path: shifting
// exponent and mantissa into a float and multiplying by 2^112 rebiases the exponent (15 ->
// 127) and turns half subnormals into the matching float normals in one multiply; only
// inf/NaN (exponent 31) need a select.
inline float half_to_float(uint16_t h) {
  const uint32_t sign = static_cast<uint32_t>(h & 0x8000u) << 16;
  const uint32_t magnitude = h & 0x7fffu;
  const float scaled = bits_to_float(magnitude << 13) * 0x1p112f;
  const uint32_t finite_bits = float_to_bits(scaled);
  const uint32_t special_bits = 0x7f800000u | ((magnitude & 0x3ffu) << 13);
  return bits_to_float(sign | (magnitude >= 0x7c00u ? special_bits : finite_bits));
}

inline uint16_t load_u16(const unsigned char* p) {
  uint16_t v;
  std::memcpy(&v, p, 2);
  return v;
}

template <uint32_t Encoding>
inline float decode_texel(const unsigned char* texels, uint64_t index) {
  if constexpr (Encoding == PCSO_ENCODING_UNORM8) {
    return static_cast<float>(texels[index]) * (1.0f / 255.0f);
  } else if constexpr (Encoding == PCSO_ENCODING_UNORM16) {
    return static_cast<float>(load_u16(texels + 2 * index)) * (1.0f / 65535.0f);
  } else if constexpr (Encoding == PCSO_ENCODING_HALF) {
    return half_to_float(load_u16(texels + 2 * index));
  } else {
    static_assert(Encoding == PCSO_ENCODING_FLOAT, "unknown encoding");
    float f;
    std::memcpy(&f, texels + 4 * index, 4);
    return f;
  }
}

// The sampler interpolates stored values and applies the UNORM scale once afterwards
// (bilinear interpolation is linear): raw_texel is q for UNORM encodings, the value
// otherwise, and raw_scale the factor that turns it into coverage.
template <uint32_t Encoding>
inline float raw_texel(const unsigned char* texels, uint64_t index) {
  if constexpr (Encoding == PCSO_ENCODING_UNORM8) {
    return static_cast<float>(texels[index]);
  } else if constexpr (Encoding == PCSO_ENCODING_UNORM16) {
    return static_cast<float>(load_u16(texels + 2 * index));
  } else {
    return decode_texel<Encoding>(texels, index);
  }
}

template <uint32_t Encoding>
constexpr float raw_scale() {
  return Encoding == PCSO_ENCODING_UNORM8 || Encoding == PCSO_ENCODING_BC4 ? 1.0f / 255.0f
         : Encoding == PCSO_ENCODING_UNORM16                               ? 1.0f / 65535.0f
                                                                           : 1.0f;
}

// The switch for callers off the hot path (introspection, verification), for the per-texel
// encodings (BC4 texels are addressed by (x, y): texel_value in sampling.h).
inline float decode_texel_any(uint32_t encoding, const unsigned char* texels, uint64_t index) {
  switch (encoding) {
    case PCSO_ENCODING_UNORM8: return decode_texel<PCSO_ENCODING_UNORM8>(texels, index);
    case PCSO_ENCODING_UNORM16: return decode_texel<PCSO_ENCODING_UNORM16>(texels, index);
    case PCSO_ENCODING_HALF: return decode_texel<PCSO_ENCODING_HALF>(texels, index);
    case PCSO_ENCODING_FLOAT: return decode_texel<PCSO_ENCODING_FLOAT>(texels, index);
    default: return 0.0f;
  }
}

}  // namespace impostor::detail
