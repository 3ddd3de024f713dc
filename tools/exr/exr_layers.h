// The EXR view of a .pcso asset: a multi-part OpenEXR file with one part per plane and level,
// and the way back. docs/exr.md describes the layout; this header includes no OpenEXR.
//
// Part `planePP.levelL` (PP at least two digits) of a 1.x file, `nodeNNN.planePP.levelL` (NNN
// at least three digits) of a 2.0 file, holds one channel `Y`: the level's coverage
// over the data window (0, 0) - (width - 1, height - 1), row 0 of the payload in the first
// scanline (y = 0, the top of the picture in a viewer), so +axis_v points down the picture.
// The display window, shared by all parts as OpenEXR requires, bounds every level. The channel is
// HALF for unorm8 and half levels and FLOAT for unorm16 and float levels (half cannot resolve the
// 1/65535 steps of unorm16), or FLOAT for every level with `all_float`. Plane and level metadata
// are typed `pcso/...` header attributes on every part; file-wide ones (bounding box, bake record,
// ...) on the first part (plane00.level0, or node 0's first level); in a 2.0 file the node's
// record on every part of the node. A 2.2 file with depth has, right after the coverage part of
// each level with a depth channel, a part `nodeNNN.planePP.levelL.depth` on the same grid: the
// stored depth texels d in `Y` (the pixel type of the coverage's, what import reads) and the
// depth z they give in `Z` (FLOAT, for people and viewers; import checks it against `Y`).
#pragma once

#include <algorithm>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "impostor/impostor.h"

namespace pcso {

// A refused or unreadable EXR, or an EXR that could not be written. what() names the file
// and, where one is at fault, the part and the attribute:
// "edited.exr: part plane05.level3: attribute pcso/normal has type string, expected v3f".
class ExrError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class ExrCompression { kNone, kZip, kPiz };

// "none", "zip", "piz"; false for anything else.
bool exr_compression_from_name(const std::string& name, ExrCompression* out);

struct ExrExportOptions {
  ExrCompression compression = ExrCompression::kZip;
  bool all_float = false;  // FLOAT channels for every level, whatever its encoding
};

struct ExrExportReport {
  uint32_t parts = 0;
  uint64_t bytes = 0;  // size of the EXR file
};

// The name of the part of plane `plane`, level `level`: "plane03.level2" (a 1.x file).
std::string exr_part_name(uint32_t plane, uint32_t level);
// The same in a 2.0 file, for node `node`: "node007.plane03.level2".
std::string exr_part_name(uint32_t node, uint32_t plane, uint32_t level);

// The name of the depth part beside coverage part `coverage_part`: "node007.plane03.level4.depth".
std::string exr_depth_part_name(const std::string& coverage_part);

// The mean occluder depth z along the normal, from the node's centre, that a depth texel d and
// its coverage texel c give with depth range h (format/SPEC.md, "Depth"), as libimpostor's
// query recovers it: h (2 d - c) / max(c, 1/256), within [-h, h]; 0 where nothing is covered.
inline float exr_texel_depth(float d, float c, float h) {
  constexpr float kMinCoverage = 1.0f / 256.0f;  // the query's floor of the divisor
  const float z = h * (d + d - c) / std::max(c, kMinCoverage);
  return std::clamp(z, -h, h);
}

// Writes the EXR of an open asset to `exr_path`, atomically. Throws ExrError.
ExrExportReport export_exr(const imp_asset* asset, const std::string& exr_path,
                           const ExrExportOptions& options = {});

// Opens `pcso_path` (verifying every payload checksum) and exports it. Throws ExrError.
ExrExportReport export_exr_file(const std::string& pcso_path, const std::string& exr_path,
                                const ExrExportOptions& options = {});

// Reads an EXR written by export_exr (possibly edited since) and returns the bytes of the
// equivalent .pcso, written by serialize_pcso and validated by libimpostor. Texels are
// re-encoded with each level's `pcso/encoding`: an unedited export gives back the original
// file byte for byte. Refuses (ExrError) a missing or extra part, a missing attribute or one
// of the wrong type, sizes that break the kernel rule, non-finite texels or texels outside
// [0, 1]; never crashes on a malformed file.
std::vector<uint8_t> pcso_from_exr(const std::string& exr_path);

// pcso_from_exr, then an atomic write of `pcso_path`: on any error the target is untouched.
// Returns the number of bytes written.
uint64_t import_exr_file(const std::string& exr_path, const std::string& pcso_path);

}  // namespace pcso
