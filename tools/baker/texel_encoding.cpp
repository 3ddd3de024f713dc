#include "texel_encoding.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "bc4_encoder.h"
#include "pcso_format.h"

namespace pcso {

uint16_t float_to_half(float value) {
  uint32_t f;
  std::memcpy(&f, &value, 4);
  const uint32_t sign = (f >> 16) & 0x8000u;
  const int32_t exponent = static_cast<int32_t>((f >> 23) & 0xffu) - 127 + 15;
  uint32_t mantissa = f & 0x7fffffu;
  if (exponent >= 31) return static_cast<uint16_t>(sign | 0x7c00u);  // overflow -> inf
  if (exponent <= 0) {
    if (exponent < -10) return static_cast<uint16_t>(sign);  // underflow -> zero
    // Subnormal half: shift the implicit-one mantissa into place, round to nearest even.
    mantissa |= 0x800000u;
    const uint32_t shift = static_cast<uint32_t>(14 - exponent);
    uint32_t half_m = mantissa >> shift;
    const uint32_t rem = mantissa & ((1u << shift) - 1);
    const uint32_t halfway = 1u << (shift - 1);
    if (rem > halfway || (rem == halfway && (half_m & 1u))) ++half_m;
    return static_cast<uint16_t>(sign | half_m);
  }
  uint32_t h = sign | (static_cast<uint32_t>(exponent) << 10) | (mantissa >> 13);
  const uint32_t rem = mantissa & 0x1fffu;
  if (rem > 0x1000u || (rem == 0x1000u && (h & 1u))) ++h;  // may carry into the exponent
  return static_cast<uint16_t>(h);
}

uint8_t quantize_unorm8(float value) {
  return static_cast<uint8_t>(std::lround(std::clamp(value, 0.0f, 1.0f) * 255.0f));
}

void encode_texels(const std::vector<float>& texels, uint32_t encoding, std::vector<uint8_t>* out) {
  const size_t n = texels.size();
  const size_t base = out->size();
  const uint32_t bytes = pcso_encoding_texel_bytes(encoding);
  if (bytes == 0) throw std::invalid_argument("unknown texel encoding " + std::to_string(encoding));
  out->resize(base + n * bytes);
  uint8_t* dst = out->data() + base;
  for (size_t i = 0; i < n; ++i) {
    const float v = std::clamp(texels[i], 0.0f, 1.0f);
    switch (encoding) {
      case PCSO_ENCODING_UNORM8: dst[i] = quantize_unorm8(v); break;
      case PCSO_ENCODING_UNORM16: {
        const uint16_t q = static_cast<uint16_t>(std::lround(v * 65535.0f));
        std::memcpy(dst + 2 * i, &q, 2);
        break;
      }
      case PCSO_ENCODING_HALF: {
        const uint16_t h = float_to_half(v);
        std::memcpy(dst + 2 * i, &h, 2);
        break;
      }
      case PCSO_ENCODING_FLOAT: std::memcpy(dst + 4 * i, &v, 4); break;
    }
  }
}

void encode_level(const std::vector<float>& texels, uint32_t width, uint32_t height,
                  uint32_t encoding, std::vector<uint8_t>* out) {
  if (texels.size() != size_t(width) * height) {
    throw std::invalid_argument("level of " + std::to_string(texels.size()) + " texels is not " +
                                std::to_string(width) + " x " + std::to_string(height));
  }
  if (encoding == PCSO_ENCODING_BC4) {
    encode_bc4(texels, width, height, out);
  } else {
    encode_texels(texels, encoding, out);
  }
}

const char* encoding_name(uint32_t encoding) {
  switch (encoding) {
    case PCSO_ENCODING_UNORM8: return "unorm8";
    case PCSO_ENCODING_UNORM16: return "unorm16";
    case PCSO_ENCODING_HALF: return "half";
    case PCSO_ENCODING_FLOAT: return "float";
    case PCSO_ENCODING_BC4: return "bc4";
    default: return "unknown";
  }
}

uint32_t encoding_from_name(const std::string& name) {
  for (uint32_t e : {PCSO_ENCODING_UNORM8, PCSO_ENCODING_UNORM16, PCSO_ENCODING_HALF,
                     PCSO_ENCODING_FLOAT, PCSO_ENCODING_BC4}) {
    if (name == encoding_name(e)) return e;
  }
  return 0;
}

}  // namespace pcso
