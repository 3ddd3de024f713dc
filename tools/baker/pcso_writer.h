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
  // With BakeSettings::depth, per level (as `levels`): the coverage-weighted mean depth of the
  // occluders along the normal, length units from the node's centre (0 where nothing is
  // covered), computed and written (the file's depth channel, format 2.2) from level
  // PCSO_DEPTH_LEVEL_BEGIN up; the images of finer levels are empty. Empty: no depth.
  std::vector<CoverageImage> depth;
  // Set (an imported EXR view): `depth` holds the depth payload's texels d themselves, written
  // as they are with this depth range h, so that an exported file comes back byte for byte.
  // Unset (the baker): `depth` holds mean depths z, written as d = c (1 + z / h) / 2 with h
  // half the node box's extent along the normal.
  bool depth_as_texels = false;
  float depth_range = 0;
  // Optional, per level (as `levels`, or empty): a payload to write as it is instead of
  // encoding the level's texels, coverage and depth channel; an empty one is encoded. An
  // imported EXR view's BC4 blocks, kept byte for byte where they still decode to its texels.
  std::vector<std::vector<uint8_t>> payloads, depth_payloads;
};

// One node of the impostor's tree: node 0 is the whole mesh, children come after their
// parent. Every node has the same plane frames as node 0, its own box, its own centre (where
// its planes pass) and its own pyramids.
struct BakedNode {
  Vec3 bbox_min, bbox_max, center;
  uint32_t first_child = 0, child_count = 0;  // nodes[first_child, +child_count); 0: a leaf
  double cutover_radius = 0;  // shafts at least this wide at the node are answered here
  uint32_t level_begin = 0;   // planes[p].levels[k] is level level_begin + k
  uint64_t triangle_count = 0;
  std::vector<BakedPlane> planes;  // P planes, the same frames as node 0's
};

struct BakedImpostor {
  double sigma_scale = 0.5;
  double covering_similarity = 0;
  pcso_bake_info bake_info{};    // filled by the caller
  std::vector<BakedNode> nodes;  // node 0 first; the file header's bbox and centre are its
};

// Removes the depth channel of every plane of every node (BakedPlane::depth, its payloads and
// range): serialize_pcso then writes exactly the bytes of a bake without depth.
void drop_depth(BakedImpostor& impostor);

// The complete file image, checksums included, in format 1.0, 2.1 or 2.2: `format_major` 2 (the
// default) writes the node table in 2.1's packing, as 2.2 with its depth channel when the planes
// have one (BakedPlane::depth; format 1 leaves depth out); 1 writes the one-impostor layout and
// refuses, with std::invalid_argument saying why, what 1.0 cannot hold (several nodes, a root that
// does not store level 0, an encoding newer than 1.0's). Inconsistent input (planes or level counts
// that differ between planes, children outside the table) is refused the same way.
std::vector<uint8_t> serialize_pcso(const BakedImpostor& impostor,
                                    uint32_t format_major = PCSO_VERSION_MAJOR);

}  // namespace pcso
