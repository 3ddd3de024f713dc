// Float coverage to the compact random-access encodings of the format.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace pcso {

// IEEE-754 binary16 bits of `value`, rounded to nearest even (finite inputs only).
uint16_t float_to_half(float value);

// Coverage (clamped to [0, 1]) as unorm8: q = round(255 v).
uint8_t quantize_unorm8(float value);

// Encodes `texels` (coverage in [0, 1]) as a per-texel PCSO_ENCODING_*; appends to `out`.
void encode_texels(const std::vector<float>& texels, uint32_t encoding, std::vector<uint8_t>* out);

// Encodes a width x height level (row-major coverage) as any PCSO_ENCODING_*, the block
// encoding BC4 (bc4_encoder.h) included; appends its payload to `out`.
void encode_level(const std::vector<float>& texels, uint32_t width, uint32_t height,
                  uint32_t encoding, std::vector<uint8_t>* out);

// Name <-> enum for the command line ("unorm8", "unorm16", "half", "float", "bc4").
const char* encoding_name(uint32_t encoding);
uint32_t encoding_from_name(const std::string& name);  // 0 if unknown

}  // namespace pcso
