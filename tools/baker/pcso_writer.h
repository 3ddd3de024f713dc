// Serialises a baked impostor into the .pcso file layout of format/SPEC.md.
#pragma once

#include <cstdint>
#include <vector>

#include "pcso_format.h"
#include "planes.h"
#include "pyramid.h"

namespace pcso {

struct BakedPlane {
  PlaneFrame frame;
  double covered_area = 0;           // world units^2, integral of level-0 coverage
  std::vector<PyramidLevel> levels;  // level 0 first; every plane has the same count
  std::vector<uint32_t> encodings;   // one PCSO_ENCODING_* per level
};

struct BakedImpostor {
  Vec3 bbox_min, bbox_max, center;
  double sigma_scale = 0.5;
  double covering_similarity = 0;
  pcso_bake_info bake_info{};  // filled by the caller
  std::vector<BakedPlane> planes;
};

// The complete file image, checksums included.
std::vector<uint8_t> serialize_pcso(const BakedImpostor& impostor);

}  // namespace pcso
