// The in-memory form of an open asset: the validated records, unpacked once at open into
// what the query's hot path wants (floats, reciprocals, direct payload pointers), so that a
// query never touches a record or re-checks a field.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "impostor/impostor.h"
#include "pcso_format.h"
#include "platform.h"

namespace impostor::detail {

// One pyramid level, ready to sample. width/height are at most 2^24 (validated), so texel
// indices and their float forms are exact.
struct Level {
  const unsigned char* texels;  // payload, row-major, not necessarily aligned
  uint32_t encoding;            // pcso_encoding
  int32_t width, height;
  float width_f, height_f;   // the same as floats, for the sampler's range test
  float origin_u, origin_v;  // outer corner of texel (0, 0)
  float inv_texel;           // 1 / texel_size
  // Continuous texel coordinates with centres on integers: fx = u * inv_texel + offset_u.
  float offset_u, offset_v;  // -origin * inv_texel - 0.5
  float texel_size;
  float radius;  // blur radius, length units; 0 at level 0
};

struct Plane {
  float normal[3], axis_u[3], axis_v[3];
  float covered_area;
  float top_radius;      // blur radius of the last level
  float wide_radius;     // where the wide-shaft rule takes over: max(top_radius, top texel / 2)
  float inv_radius1;     // 1 / blur radius of level 1 (0 if none): a first guess of the level
  uint32_t first_level;  // index of level 0 in Asset::levels
};

}  // namespace impostor::detail

struct imp_asset {
  impostor::detail::MappedFile mapping;  // empty when opened from caller memory
  const unsigned char* bytes = nullptr;
  uint64_t size = 0;

  pcso_file_header header{};
  pcso_bake_info bake{};
  std::string source_name, tool_version;  // NUL-terminated copies of the bake strings

  uint32_t plane_count = 0, level_count = 0;
  float bbox_min[3]{}, bbox_max[3]{}, center[3]{};
  float bbox_center[3]{};  // for the cull's t*; header.center is where the planes pass
  float diagonal = 0;      // |bbox_max - bbox_min|, for IMP_FLAG_SHORT_SHAFT

  std::vector<impostor::detail::Plane> planes;
  // Normals again, structure-of-arrays and zero-padded to a multiple of 8 planes, so the
  // similarity loop over all planes vectorises.
  std::vector<float> normal_x, normal_y, normal_z;
  std::vector<impostor::detail::Level> levels;   // plane-major, p * L + l
  std::vector<pcso_level_record> level_records;  // verbatim, for introspection
  std::vector<pcso_plane_record> plane_records;  // verbatim, for introspection
};
