// The in-memory form of an open asset: the validated records, unpacked once at open into
// what the query's hot path wants (floats, reciprocals, direct payload pointers), so that a
// query never touches a record or re-checks a field.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "impostor/impostor.h"
#include "object_bound.h"
#include "pcso_format.h"
#include "platform.h"

namespace impostor::detail {

// One pyramid level, ready to sample. width/height are at most 2^24 (validated), so texel
// indices and their float forms are exact. The vectors come first: the query's lookup
// (sampling.h) reads them, `texels` and `stride`, all in the first 64 bytes.
struct alignas(16) Level {
  // The lookup's constants in lanes 1 and 2 (u, v), lanes 0 and 3 zero: continuous texel
  // coordinates with centres on integers are f = p * scale4 + offset4, and all four taps are
  // inside the grid when 0 <= f < last4.
  float scale4[4];              // (0, inv_texel, inv_texel, 0)
  float offset4[4];             // (0, offset_u, offset_v, 0)
  float last4[4];               // (0, last_x, last_y, 0)
  const unsigned char* texels;  // payload, row-major, not necessarily aligned (BC4: block map)
  uint64_t stride;              // texels per row (= width); BC4: blocks per row
  // The same, as scalars, for the portable and border paths.
  float inv_texel;           // 1 / texel_size
  float offset_u, offset_v;  // -origin * inv_texel - 0.5
  float last_x, last_y;      // width - 1, height - 1
  int32_t width, height;
  float width_f, height_f;   // width, height as floats, for the border path's range test
  float radius;              // blur radius, length units; 0 at level 0
  uint32_t encoding;         // pcso_encoding
  float origin_u, origin_v;  // outer corner of texel (0, 0)
  float texel_size;
  const unsigned char* blocks;  // BC4: the stored blocks, after the block map; else nullptr
};

// A plane and what its query needs; the first 64 bytes are all that a candidate reads
// before it touches texels (the rest only for shafts wider than the pyramid).
struct alignas(64) Plane {
  // The columns of the 3x3 matrix whose rows are normal, axis_u and axis_v, each padded to
  // four floats: M x = sum_k x_k frame[k] gives (dot(n, x), dot(u, x), dot(v, x)) in three
  // lanes of one SSE register (the fourth lane is 0).
  alignas(16) float frame[3][4];
  const Level* levels;  // its level_count levels, &Asset::levels[first_level]
  float inv_radius1;    // 1 / blur radius of level 1 (0 if none): a first guess of the level
  float wide_radius;    // where the wide-shaft rule takes over: max(top_radius, top texel / 2)
  float covered_area;
  float top_radius;      // blur radius of the last level
  uint32_t first_level;  // index of level 0 in Asset::levels
  // The depth channel (a 2.2 file with depth), levels beside `levels` (depth[k] has the grid
  // and encoding of levels[k]; its texels are c (1 + z / depth_range) / 2 for coverage c and
  // mean occluder depth z along the normal), readable from depth[depth_first] on; nullptr
  // without depth.
  const Level* depth;
  uint32_t depth_first;
  float depth_range;
};

// Direction -> candidate planes for the automatic threshold, built at open
// (asset_validate.cpp), so that a query at a dense plane set tests the few planes near its
// direction instead of all of them. Directions are folded onto a half cube map (d and -d
// select the same planes): face k holds the directions whose largest component is along
// axis k, at (u, v) = (d[k+1], d[k+2]) / d[k] (axes mod 3) in [-1, 1]^2, cut into side^2
// cells. A cell lists, in increasing index order, every plane that can reach `threshold`
// for some direction of the cell (and a little beyond its borders, for the rounding of the
// cell index) no longer than sqrt(kCandidateMaxLength2): a superset of the candidates of any such
// direction, in the order of the full scan, so the sums are the same bit for bit.
//
// Each list entry also carries its plane's normal, structure-of-arrays like imp_asset's, so
// that the query tests a list in SSE registers exactly as it scans all planes (the same
// floats, the same products). The normal arrays have kCandidatePadding zero entries past the
// last list: a step of 4 may read past a list's end, into the next list or the padding, and
// masks those lanes off.
constexpr uint32_t kCandidatePadding = 3;
struct CandidateTable {
  uint32_t side = 0;             // cells along a face side; 0: no table, queries scan every plane
  float half_side = 0;           // side / 2: the cell column is (u + 1) half_side
  float last = 0;                // side - 0.5, the clamp of that before truncation
  float threshold = 0;           // what the lists are conservative for
  uint32_t max_list = 0;         // the longest list
  std::vector<uint32_t> first;   // 3 side^2 + 1 offsets into `planes`
  std::vector<uint16_t> planes;  // the lists, cell after cell
  std::vector<float> normal_x, normal_y, normal_z;  // normal of planes[i], then the padding
};

// Directions longer than this (the shaft invariant is |d| = 1) scan every plane: the
// table's bound on |dot(d, n)| assumes it. As a bound on |d|^2.
constexpr float kCandidateMaxLength2 = 1.0002f;

// A box in the layout of the cull: x, y, z and a zero lane, 16-byte aligned, so that the
// three axes are tested in one SSE register.
struct alignas(16) Box4 {
  float lo[4], hi[4], center[4];
};

// One node of the asset's tree of impostors. Node 0 is the whole asset; children come after
// their parent; every node has the same plane directions as node 0 (so one CandidateTable
// serves them all) but its own box, centre and pyramids.
struct Node {
  Box4 box;         // the node's object-space box (+ centre lane), for the cull
  float center[3];  // where the node's planes pass
  float diagonal;
  float contact_margin;  // 1e-3 diagonal, at least a texel of its finest level (unpack_nodes)
  float cutover_radius;  // a shaft whose footprint radius at the node is at least this is
                         // answered from this node's impostor; 0 at leaves
  uint32_t first_child, child_count;  // nodes[first_child, first_child + child_count); 0: leaf
  uint32_t first_plane;               // its P planes: imp_asset::planes[first_plane + p]
  uint32_t level_begin, level_end;    // levels stored; Plane::levels[k] is level level_begin + k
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
  // The encoding of every level when they all share one (what the baker writes), else 0:
  // queries pick a sampler specialised for it once per query instead of once per texel.
  uint32_t encoding = 0;
  float bbox_min[3]{}, bbox_max[3]{}, center[3]{};
  impostor::detail::Box4 box{};  // the bbox and its centre (the cull's t*) for the cull;
                                 // header.center is where the planes pass
  float diagonal = 0;            // |bbox_max - bbox_min|, for IMP_FLAG_SHORT_SHAFT
  float contact_margin = 0;      // node 0's: an end this near the box is in contact
  // The similarity threshold IMP_SIMILARITY_AUTO resolves to for this asset.
  float auto_threshold = 0;

  std::vector<impostor::detail::Plane> planes;  // node-major: nodes[n].first_plane + p
  // Normals again, structure-of-arrays and zero-padded to a multiple of 4 planes, so the
  // similarity loop over all planes runs in SSE registers with no scalar tail.
  std::vector<float> normal_x, normal_y, normal_z;
  // The planes near each direction for the automatic threshold (side 0 when it would not
  // pay: few planes, or lists that would not fit its memory budget).
  impostor::detail::CandidateTable candidates;
  // Per node, the polytope that bounds its mesh tighter than its box (object_bound.h): node
  // 0's vertices for the world boxes of turned instances, every node's sides for the ends of
  // shafts that reach into its box; empty when it is degenerate (the box serves). Computed
  // at the asset's first scene instance or first end in a node's box, not at open
  // (object_bound, asset_validate.h): a reader that never needs it does not pay for it.
  struct NodeBound {
    std::once_flag once;
    std::atomic<bool> ready{false};  // set once `bound` is: the fast path
    impostor::detail::MeshBound bound;
  };
  mutable std::unique_ptr<NodeBound[]> node_bounds;  // nodes.size() of them
  // The tree (node 0 = the whole mesh; a 1.x file is that one node), each node's P planes
  // (node n's at nodes[n].first_plane = n * P) and every node's levels, in the order of the
  // level records (node-major, then plane-major).
  std::vector<impostor::detail::Node> nodes;
  std::vector<impostor::detail::Level> levels;
  // The depth channel beside `levels` (2.2 with PCSO_FLAG_DEPTH; empty otherwise): entry i is
  // level record i's depth (unset below the header's depth_level_begin).
  std::vector<impostor::detail::Level> depth_levels;
  std::vector<pcso_depth_record> depth_records;  // verbatim, as level_records
  // IMP_OPEN_DECODE_BLOCKS: every BC4 level's texels (coverage, then depth), decoded to one
  // byte each, row-major; those levels' Level records point here as UNORM8 levels.
  std::unique_ptr<unsigned char[]> decoded;
  std::vector<pcso_level_record2> level_records;  // verbatim (1.x: node 0), for introspection
  std::vector<pcso_plane_record> plane_records;   // verbatim, for introspection
  std::vector<pcso_node_record> node_records;     // verbatim (1.x: made from the header)
};
