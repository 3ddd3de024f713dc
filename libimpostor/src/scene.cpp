// Scenes: instances of assets under affine transforms; a shaft's visibility through a scene
// is the product over the instances it meets (the occluders are taken as uncorrelated).
//
// Each instance stores its inverse transform and the two radius scales a world shaft needs
// in object space, so a query carries the shaft over with a dozen multiplies. The commit
// builds a BVH over the instances' world boxes (bvh.h); a query descends the nodes whose box
// its envelope may reach and asks the instances of the leaves it reaches, behind the same
// world-box cull as before.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <new>
#include <stdexcept>
#include <vector>

#include "asset.h"
#include "asset_validate.h"
#include "bvh.h"
#include "coherent_order.h"
#include "error.h"
#include "lanes.h"
#include "query.h"
#include "sigma.h"

namespace impostor::detail {
namespace {

// What a query needs of an instance it carries into object space, in one cache line: the
// leaves (LeafBlock) hold what the cull before it reads, so that a forest's records stay
// small enough for the caches.
struct alignas(64) Instance {
  float inv[12];               // [A^-1 | -A^-1 t], row-major: world -> object
  float envelope_scale;        // largest singular value of A^-1: bounds how far any world length
                               // can stretch, so the culling envelope never shrinks too much
  float footprint_area_scale;  // |det A^-1|: with 1 / |A^-1 d| it maps cross-section areas
  const imp_asset* asset;
};
static_assert(sizeof(Instance) == 64, "one instance record per cache line");

// What the commit needs of an instance besides its record.
struct Placement {
  Box4 world;     // box of the transformed bbox, for the world-space cull
  uint32_t mask;  // imp_scene_set_instance_mask; IMP_MASK_ALL when added
  uint32_t id;    // imp_scene_add_instance's answer
};

// A leaf's instances as the query tests them, in two cache lines: their world boxes side by
// side (one SSE register per coordinate: the four instance culls in one pass), where their
// records start, and their masks. Lanes past `count` have empty masks. (The instance a query
// skips is found by its record's index, imp_scene::slot, not by its id.)
struct alignas(64) LeafBlock {
  float lo[3][4], hi[3][4];  // Placement::world, lo[axis][k] for instances[first + k]
  uint32_t first, count;
  uint32_t live;  // bit k: instance k's mask is not 0 (what a query of every mask bit keeps)
  uint32_t reserved;
  uint32_t mask[4];
};
static_assert(kBvhMaxLeafSize <= 4, "a leaf's instances fit one LeafBlock");
static_assert(sizeof(LeafBlock) == 128, "a leaf in two lines");
// No instance to skip (WalkParams::skip_record).
constexpr uint64_t kNoRecord = UINT64_MAX;
static_assert(sizeof(BvhWideNode) % 64 == 0 && alignof(BvhWideNode) == 64, "nodes on lines");
static_assert(kBvhWidth % 4 == 0 && kBvhWidth <= 8, "children in SSE registers, 8 bits");

// Largest eigenvalue of a symmetric 3x3 matrix (the closed form of Smith, 1961).
double largest_symmetric_eigenvalue(const double m[3][3]) {
  const double p1 = m[0][1] * m[0][1] + m[0][2] * m[0][2] + m[1][2] * m[1][2];
  const double q = (m[0][0] + m[1][1] + m[2][2]) / 3.0;
  const double p2 = (m[0][0] - q) * (m[0][0] - q) + (m[1][1] - q) * (m[1][1] - q) +
                    (m[2][2] - q) * (m[2][2] - q) + 2.0 * p1;
  const double p = std::sqrt(p2 / 6.0);
  if (!(p > 0.0)) return q;  // a multiple of the identity
  double b[3][3];
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) b[i][j] = (m[i][j] - (i == j ? q : 0.0)) / p;
  }
  const double det_b = b[0][0] * (b[1][1] * b[2][2] - b[1][2] * b[2][1]) -
                       b[0][1] * (b[1][0] * b[2][2] - b[1][2] * b[2][0]) +
                       b[0][2] * (b[1][0] * b[2][1] - b[1][1] * b[2][0]);
  const double r = std::fmax(-1.0, std::fmin(1.0, det_b / 2.0));
  const double phi = std::acos(r) / 3.0;
  return q + 2.0 * p * std::cos(phi);
}

// The box of the points p[0, count) under x -> A x + t, in doubles (an empty box for no
// points).
void transformed_bounds(const double a[3][3], const double t[3], const Point3d* p, size_t count,
                        double lo[3], double hi[3]) {
  for (int i = 0; i < 3; ++i) {
    lo[i] = INFINITY;
    hi[i] = -INFINITY;
  }
  for (size_t k = 0; k < count; ++k) {
    for (int i = 0; i < 3; ++i) {
      const double w = a[i][0] * p[k][0] + a[i][1] * p[k][1] + a[i][2] * p[k][2] + t[i];
      lo[i] = w < lo[i] ? w : lo[i];
      hi[i] = w > hi[i] ? w : hi[i];
    }
  }
}

// The world shaft `s` in the object space of `inst`.
inline imp_shaft to_object_space(const Instance& inst, const imp_shaft& s) {
  const float* m = inst.inv;
  imp_shaft o;
  for (int i = 0; i < 3; ++i) {
    o.origin[i] = m[4 * i] * s.origin[0] + m[4 * i + 1] * s.origin[1] + m[4 * i + 2] * s.origin[2] +
                  m[4 * i + 3];
    o.dir[i] = m[4 * i] * s.dir[0] + m[4 * i + 1] * s.dir[1] + m[4 * i + 2] * s.dir[2];
  }
  // A world length t along d becomes scale * t along the normalised object direction.
  const float scale = std::sqrt(o.dir[0] * o.dir[0] + o.dir[1] * o.dir[1] + o.dir[2] * o.dir[2]);
  const float inv_scale = 1.0f / scale;
  for (int i = 0; i < 3; ++i) o.dir[i] *= inv_scale;
  o.t0 = s.t0 * scale;
  o.t1 = s.t1 * scale;
  // Envelope: r'(t') = rho r(t' / scale).
  o.r0 = inst.envelope_scale * s.r0;
  o.k = inst.envelope_scale * s.k * inv_scale;
  // Footprint: a cross-section of area alpha perpendicular to d maps to one of area
  // |det A^-1| alpha / |A^-1 d| perpendicular to d' (volume over length); radius^2 scales so.
  const float f = inst.footprint_area_scale * inv_scale;
  o.c0 = f * s.c0;
  o.c1 = f * s.c1 * inv_scale;
  o.c2 = f * s.c2 * inv_scale * inv_scale;
  o.reserved[0] = o.reserved[1] = o.reserved[2] = 0.0f;
  return o;
}

}  // namespace
}  // namespace impostor::detail

struct imp_scene {
  // In the order of the tree's leaves since the last commit (a leaf's instances side by side,
  // so that a query reads them in one sweep), new ones at the end.
  std::vector<impostor::detail::Instance> instances;
  std::vector<impostor::detail::Placement> placements;  // placements[i] goes with instances[i]
  std::vector<uint32_t> slot;                           // id -> index into instances
  bool committed = false;                               // no change since the last commit
  impostor::detail::BvhWide bvh;                        // over the instances' world boxes; a leaf
                                                        // child's `first` indexes `leaves`
  std::vector<impostor::detail::LeafBlock> leaves;
  std::vector<std::array<uint32_t, impostor::detail::kBvhWidth>> masks;  // per node and
                                                                         // child: OR of the
                                                                         // masks below
};

namespace impostor::detail {
namespace {

// The node test: may the shaft's envelope reach an instance inside a child's box? The
// instance's cull (cull_box) grows its world box by max(2 r(t_c), r(t_w)), t_c and t_w the
// clamped projections of its centre and of its corner where r is largest; here the same slab
// test runs on the child's box grown by 2 max r over the box, at least as much. r is linear
// in t, so its largest value is at one of the two extreme projections of the box onto the
// centre line, its corners nearest and farthest along d. Every step is the instance test's
// float arithmetic, in the same order, applied to values at least as large (a box holds its
// instances' boxes; float rounding is monotone), so the child passes whenever one of its
// instances would. Near a ground point a cone to a far light stays thin: each box is grown by
// the width at its own far side, not by the width at the light.
//
// The portable form for one box, and the SSE path's fallback for directions with a zero
// component.
inline bool box_met_portable(const float lo_box[3], const float hi_box[3], const imp_shaft& s) {
  Box4 box{};
  for (int i = 0; i < 3; ++i) {
    box.lo[i] = lo_box[i];
    box.hi[i] = hi_box[i];
  }
  // The largest r over the box, at its widest corner's projection (the corner the lanes'
  // test reads, the same sums), then the instance cull itself on this box with the envelope
  // held at that r (r + 0 t = r).
  const float wide[3] = {widest_corner(box, s, 0), widest_corner(box, s, 1),
                         widest_corner(box, s, 2)};
  imp_shaft held = s;
  held.r0 = radius_at(s, wide);
  held.k = 0.0f;
  return cull_box_portable(box, held) == kMet;
}

// Bit i set: the shaft may reach child i of `n`.
inline uint32_t children_met_portable(const BvhWideNode& n, const imp_shaft& s) {
  uint32_t met = 0;
  for (uint32_t i = 0; i < n.children; ++i) {
    const float lo[3] = {n.lo[0][i], n.lo[1][i], n.lo[2][i]};
    const float hi[3] = {n.hi[0][i], n.hi[1][i], n.hi[2][i]};
    if (box_met_portable(lo, hi, s)) met |= 1u << i;
  }
  return met;
}

#if defined(PCSO_INTERNAL_HAVE_LANES)
namespace sse2 {
using L = Sse2Lanes;
#include "lanes_kernels.h"
}  // namespace sse2

// What the node and leaf tests need of a shaft, once per query: its values in every lane of
// an SSE register.
struct NodeShaft {
  sse2::LaneShafts lanes;
  bool axis_parallel;  // d has a zero component: the portable tests
  // boxes_reached_at's side per axis, hi or lo, as the offset in bytes of a node's hi[i] or
  // lo[i] (one load, not a branch per axis and node)
  uint32_t wide_at[3];
  NodeShaft() = default;
  explicit NodeShaft(const imp_shaft& s)
      : lanes(sse2::broadcast(s)), axis_parallel(sse2::axis_parallel_lanes(lanes) != 0) {
    for (int i = 0; i < 3; ++i) {
      const bool hi = (s.dir[i] > 0.0f) != (s.k < 0.0f);  // widest_corner (query.h)
      wide_at[i] =
          static_cast<uint32_t>((hi ? offsetof(BvhWideNode, hi) : offsetof(BvhWideNode, lo)) +
                                sizeof(float[kBvhWidth]) * size_t(i));
    }
  }
};

// box_met_portable for the children, four at once, with the same answers: boxes_reached_at
// computes only the one of its two projections that it keeps. Unused children have zero
// boxes; their bits are cleared.
PCSO_INTERNAL_ALWAYS_INLINE uint32_t children_met(const BvhWideNode& n, const imp_shaft& s,
                                                  const NodeShaft& ns) {
  if (ns.axis_parallel) return children_met_portable(n, s);
  uint32_t met = 0;
  for (uint32_t c = 0; c < kBvhWidth; c += 4) {
    __m128 lo[3], hi[3], wide[3];
    for (int i = 0; i < 3; ++i) {
      lo[i] = _mm_load_ps(n.lo[i] + c);
      hi[i] = _mm_load_ps(n.hi[i] + c);
      wide[i] = _mm_load_ps(
          reinterpret_cast<const float*>(reinterpret_cast<const char*>(&n) + ns.wide_at[i]) + c);
    }
    met |= sse2::boxes_reached_at(lo, hi, wide, ns.lanes) << c;
  }
  return met & ((1u << n.children) - 1u);
}

// Bit i set: child i of `n` is a leaf.
inline uint32_t leaf_children(const BvhWideNode& n) {
  static_assert(kBvhWidth == 8, "the counts in one 64-bit load");
  const __m128i inner = _mm_cmpeq_epi8(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(n.count)),
                                       _mm_setzero_si128());
  return ~static_cast<uint32_t>(_mm_movemask_epi8(inner)) & 0xffu;
}

// Bit k set: the leaf's instance k has a mask that meets the query's.
inline uint32_t leaf_masks_kept(const LeafBlock& leaf, uint32_t instance_mask) {
  const __m128i mask = _mm_load_si128(reinterpret_cast<const __m128i*>(leaf.mask));
  const __m128i dropped = _mm_cmpeq_epi32(
      _mm_and_si128(mask, _mm_set1_epi32(static_cast<int>(instance_mask))), _mm_setzero_si128());
  return ~static_cast<uint32_t>(_mm_movemask_ps(_mm_castsi128_ps(dropped))) & 15u;
}

// Bit k set: the shaft meets the world box of the leaf's instance k (cull_box of each, the
// four at once). Precondition: !ns.axis_parallel.
inline uint32_t leaf_boxes_met(const LeafBlock& leaf, const NodeShaft& ns) {
  return sse2::cull_boxes(leaf.lo, leaf.hi, ns.lanes);
}
#else
struct NodeShaft {
  bool axis_parallel = true;  // every test the portable one
  NodeShaft() = default;
  explicit NodeShaft(const imp_shaft&) {}
};
inline uint32_t children_met(const BvhWideNode& n, const imp_shaft& s, const NodeShaft&) {
  return children_met_portable(n, s);
}
inline uint32_t leaf_children(const BvhWideNode& n) {
  uint32_t leaves = 0;
  for (uint32_t i = 0; i < kBvhWidth; ++i) leaves |= static_cast<uint32_t>(n.count[i] != 0) << i;
  return leaves;
}
inline uint32_t leaf_masks_kept(const LeafBlock& leaf, uint32_t instance_mask) {
  uint32_t kept = 0;
  for (uint32_t k = 0; k < 4; ++k)
    kept |= static_cast<uint32_t>((leaf.mask[k] & instance_mask) != 0) << k;
  return kept;
}
inline uint32_t leaf_boxes_met(const LeafBlock&, const NodeShaft&) {
  return 0;  // never called: axis_parallel
}
#endif

// Instance k of the scene met by world shaft `s`: multiplies `visibility` by its
// visibility; false when it fell below the cut. With `variance` (the sigma query), also
// carries the variance of the product (sigma.h) through the factor.
inline bool visit_instance(const Instance& inst, const QueryParams& q, const imp_shaft& s,
                           float& visibility, bool& met_any, uint32_t& flags, float* variance) {
  const imp_shaft local = to_object_space(inst, s);
  uint32_t f = 0;
  const float occ = occlusion(*inst.asset, q, local, f);
  if (f & IMP_FLAG_CULLED) return true;
  met_any = true;
  flags |= f;
  const float v = clamp01(1.0f - occ);  // the asset query's answer
  if (variance != nullptr)
    *variance =
        product_variance(*variance, visibility, v, answer_sigma(*inst.asset, q, local, v, f));
  visibility *= v;
  return !(visibility < q.min_visibility);
}

// The instance queries of a batch's walks, gathered and answered a run of one asset at a time
// through the asset's batch query (which answers every shaft bit for bit as the one-shaft
// query does, for fewer instructions a shaft); then each shaft's factors multiply in the
// order its walk met them, up to the first that takes the product below the opacity cut: the
// answers of walks that visit their instances at once (for a query without sigma; a walk
// with a cut asks more instances than it needs, where its product fell below it).
class InstanceBatch {
 public:
  InstanceBatch(const imp_query_config* config, float min_visibility, size_t shafts)
      : config_(config),
        min_visibility_(min_visibility),
        visibility_(shafts, 1.0f),
        flags_(shafts, 0u),
        met_(shafts, kNone),
        local_(new imp_shaft[kCapacity]),
        asset_(new const imp_asset*[kCapacity]),
        owner_(new uint32_t[kCapacity]),
        answer_(new float[kCapacity]),
        answer_flags_(new uint32_t[kCapacity]),
        record_(new const Instance*[kCapacity]),
        world_(new const imp_shaft*[kCapacity]) {}

  // Instance `inst`, met by the world shaft `s` of walk `shaft` of the batch.
  void add(size_t shaft, const Instance& inst, const imp_shaft& s) {
    record_[size_] = &inst;
    world_[size_] = &s;
    owner_[size_] = static_cast<uint32_t>(shaft);
    __builtin_prefetch(&inst);
    if (++size_ == kCapacity) flush();
  }

  // Answers the instances gathered so far and multiplies them into their shafts' products.
  void flush() {
    const size_t n = size_;
    for (size_t i = 0; i < n; ++i) {
      local_[i] = to_object_space(*record_[i], *world_[i]);
      asset_[i] = record_[i]->asset;
    }
    for (size_t begin = 0; begin < n;) {
      size_t end = begin + 1;
      while (end < n && asset_[end] == asset_[begin]) ++end;
      const imp_result r =
          imp_asset_query_batch(asset_[begin], config_, &local_[begin], end - begin,
                                &answer_[begin], &answer_flags_[begin]);
      if (r == IMP_ERROR_OUT_OF_MEMORY) throw std::bad_alloc();
      if (r != IMP_OK) throw std::logic_error("the scene's config refused by its asset");
      begin = end;
    }
    for (size_t i = 0; i < n; ++i) {
      const uint32_t k = owner_[i];
      if ((answer_flags_[i] & IMP_FLAG_CULLED) || met_[k] == kBelowCut) continue;
      flags_[k] |= answer_flags_[i];
      visibility_[k] *= answer_[i];
      met_[k] = visibility_[k] < min_visibility_ ? kBelowCut : kMet;
    }
    size_ = 0;
  }

  // Walk k's answer, once every walk is over and flush() has run.
  float visibility(size_t k) const { return clamp01(visibility_[k]); }
  uint32_t flags(size_t k) const {
    return met_[k] != kNone ? flags_[k] : uint32_t(IMP_FLAG_CULLED);
  }

 private:
  static constexpr size_t kCapacity = 1024;   // instances gathered before a flush
  enum : uint8_t { kNone, kMet, kBelowCut };  // per walk: no instance met yet, ...
  const imp_query_config* config_;
  float min_visibility_;
  std::vector<float> visibility_;  // per walk
  std::vector<uint32_t> flags_;
  std::vector<uint8_t> met_;
  // kCapacity places each, the first size_ in use: per instance gathered, its object-space
  // shaft, its asset, its walk, and its answer once flushed (fixed arrays, left uninitialised
  // until written: an add is three stores, no capacity test of three vectors).
  size_t size_ = 0;
  std::unique_ptr<imp_shaft[]> local_;
  std::unique_ptr<const imp_asset*[]> asset_;
  std::unique_ptr<uint32_t[]> owner_;
  std::unique_ptr<float[]> answer_;
  std::unique_ptr<uint32_t[]> answer_flags_;
  std::unique_ptr<const Instance*[]> record_;
  std::unique_ptr<const imp_shaft*[]> world_;
};

// Bit k set: the query visits the leaf's instance k (its mask kept, its record not
// `skip_record`, its world box met by the shaft's envelope). The scalar path (and an
// axis-parallel shaft) tests the instances one by one; the others test the leaf's four boxes
// in one pass. `plain`: the query asks every mask bit and skips no instance of the scene.
inline uint32_t leaf_met(const LeafBlock& leaf, const QueryParams& q, bool plain,
                         uint64_t skip_record, const imp_shaft& s, const NodeShaft& ns) {
  if (q.simd == IMP_SIMD_SCALAR || ns.axis_parallel) {
    uint32_t met = 0;
    for (uint32_t k = 0; k < leaf.count; ++k) {
      if (uint64_t(leaf.first) + k == skip_record || (leaf.mask[k] & q.instance_mask) == 0)
        continue;
      Box4 world{};  // Placement::world again, its centre rounded the same way
      for (int axis = 0; axis < 3; ++axis) {
        world.lo[axis] = leaf.lo[axis][k];
        world.hi[axis] = leaf.hi[axis][k];
        world.center[axis] = 0.5f * (world.lo[axis] + world.hi[axis]);
      }
      if (cull_box(world, s) == kMet) met |= 1u << k;
    }
    return met;
  }
  uint32_t kept = plain ? leaf.live : leaf_masks_kept(leaf, q.instance_mask);
  if (const uint64_t at = skip_record - leaf.first; at < leaf.count) kept &= ~(1u << at);
  return kept != 0 ? leaf_boxes_met(leaf, ns) & kept : 0u;
}

// A hint that `p`'s cache line will be read soon.
inline void prefetch_line(const void* p) {
#if defined(__GNUC__)
  __builtin_prefetch(p);
#else
  (void)p;
#endif
}

// Both cache lines of a record of two lines on a line boundary (the part of a leaf that a
// plain query reads), or of an imp_shaft (64 bytes, anywhere).
inline void prefetch_two_lines(const void* first, const void* second) {
  prefetch_line(first);
  prefetch_line(second);
}
inline void prefetch_two_lines(const void* record) {
  prefetch_two_lines(record, static_cast<const char*>(record) + 64);
}

// Every cache line of a node (on a line boundary).
inline void prefetch_lines(const BvhWideNode* node) {
  for (size_t line = 0; line < sizeof(BvhWideNode); line += 64)
    prefetch_line(reinterpret_cast<const char*>(node) + line);
}

// One shaft's walk through the tree: depth first; in each node the leaves met in child order
// (each leaf's instances met in order), then the inner children met in child order: the order
// of the instances met (and so the rounding of the product) is the tree's, whatever the
// thread, the call or the walks beside it.
//
// A walk goes one item of its stack at a time. Walked alone (kDeferred false), a node's
// leaves and their instances are visited at once and only inner children are pushed. A batch
// through a large scene takes several walks in turn (kDeferred true): a node pushes its leaves
// too and a leaf the instances it meets (one item), each item's records prefetched as it is
// pushed and read when the walk comes back to it, while the other walks' steps hide the wait
// for memory. The items are pushed so that they pop in the same order.
enum WalkItem : uint32_t { kNodeItem, kLeafItem, kInstancesItem };

// A node pops one item and pushes at most kBvhWidth (its children), a leaf at most 1: at most
// kBvhWidth - 1 pending siblings per level of the path, and kBvhWidth on top.
constexpr uint32_t kWalkStack = (kBvhWidth - 1) * kBvhMaxDepth + kBvhWidth;

struct Walk {
  const imp_shaft* s = nullptr;
  size_t shaft = 0;  // the shaft's index in its batch
  NodeShaft ns;
  float visibility = 1.0f;
  float variance = 0.0f;  // of the product (sigma.h), when asked
  uint32_t flags = 0;
  bool met_any = false;
  uint32_t top = 0;
  // index << 6 | instances << 2 | WalkItem: a node, a leaf, or the instances of a leaf
  // (bit k of `instances`: instance index + k)
  uint64_t item[kWalkStack];

  void push(WalkItem kind, uint32_t index, uint32_t instances = 0) {
    item[top++] = uint64_t(index) << 6 | instances << 2 | kind;
  }
};

inline void start_walk(const imp_scene& scene, const imp_shaft& s, size_t index, Walk& w) {
  w.s = &s;
  w.shaft = index;
  w.ns = NodeShaft(s);
  w.visibility = 1.0f;
  w.variance = 0.0f;
  w.flags = 0;
  w.met_any = false;
  w.top = 0;
  if (!scene.bvh.nodes.empty()) w.push(kNodeItem, 0);
}

// What a query asks of every step of its walks.
struct WalkParams {
  const imp_scene& scene;
  // The scene's arrays, read on every step (held here, not reloaded from their vectors after
  // each store a step makes)
  const BvhWideNode* nodes;
  const LeafBlock* leaves;
  const Instance* instances;
  const QueryParams& q;
  bool prune_masks;       // subtrees whose masks miss the query's are skipped (with every bit
                          // asked, the instances' own test suffices)
  bool variance;          // the walk carries the variance of the product (the sigma query)
  bool plain;             // every mask bit asked, no instance of the scene skipped (leaf_met)
  uint64_t skip_record;   // index into imp_scene::instances of skip_instance, or kNoRecord
  InstanceBatch* gather;  // where the instances met go (null: visited at once)
};

inline WalkParams walk_params(const imp_scene& scene, const QueryParams& q, bool variance,
                              InstanceBatch* gather = nullptr) {
  const bool every_mask = q.instance_mask == IMP_MASK_ALL;
  const uint64_t skip =
      q.skip_instance < scene.slot.size() ? uint64_t(scene.slot[q.skip_instance]) : kNoRecord;
  return {scene,
          scene.bvh.nodes.data(),
          scene.leaves.data(),
          scene.instances.data(),
          q,
          !every_mask,
          variance,
          every_mask && skip == kNoRecord,
          skip,
          gather};
}

// The walk's top item (precondition: w.top > 0). False when the product fell below the cut
// (an instance was met, so the flags need no IMP_FLAG_CULLED).
template <bool kDeferred>
PCSO_INTERNAL_ALWAYS_INLINE bool walk_item(const WalkParams& p, Walk& w) {
  const imp_scene& scene = p.scene;
  const uint64_t top = w.item[--w.top];
  const uint32_t index = static_cast<uint32_t>(top >> 6);
  auto visit = [&](uint32_t instance) {
    const Instance& inst = p.instances[instance];
    if (p.gather != nullptr) {
      p.gather->add(w.shaft, inst, *w.s);
      return true;
    }
    return visit_instance(inst, p.q, *w.s, w.visibility, w.met_any, w.flags,
                          p.variance ? &w.variance : nullptr);
  };
  switch (kDeferred ? static_cast<WalkItem>(top & 3u) : kNodeItem) {
    case kNodeItem: {
      const BvhWideNode& n = p.nodes[index];
      uint32_t met = children_met(n, *w.s, w.ns);
      if (p.prune_masks) {
        for (uint32_t i = 0; i < n.children; ++i) {
          if ((scene.masks[index][i] & p.q.instance_mask) == 0) met &= ~(1u << i);
        }
      }
      // The children met as bit sets, walked without a branch per child (which children a
      // shaft meets is unpredictable), the last to pop pushed first.
      const uint32_t leaf_bits = leaf_children(n);
      if (!kDeferred) {
        for (uint32_t leaves = met & leaf_bits; leaves != 0; leaves &= leaves - 1) {
          const LeafBlock& leaf = p.leaves[n.first[lowest_bit(leaves)]];
          for (uint32_t hit = leaf_met(leaf, p.q, p.plain, p.skip_record, *w.s, w.ns); hit != 0;
               hit &= hit - 1) {
            if (!visit(leaf.first + lowest_bit(hit))) return false;
          }
        }
      }
      for (uint32_t inner = met & ~leaf_bits; inner != 0;) {
        const uint32_t i = highest_bit(inner);
        inner &= ~(1u << i);
        if (kDeferred) prefetch_lines(&p.nodes[n.first[i]]);
        w.push(kNodeItem, n.first[i]);
      }
      if (kDeferred) {
        for (uint32_t leaves = met & leaf_bits; leaves != 0;) {
          const uint32_t i = highest_bit(leaves);
          leaves &= ~(1u << i);
          const LeafBlock& leaf = p.leaves[n.first[i]];
          prefetch_two_lines(&leaf);
          w.push(kLeafItem, n.first[i]);
        }
      }
      break;
    }
    case kLeafItem: {  // deferred walks only
      const LeafBlock& leaf = p.leaves[index];
      const uint32_t hits = leaf_met(leaf, p.q, p.plain, p.skip_record, *w.s, w.ns);
      if (hits == 0) break;
      if (p.gather != nullptr) {
        for (uint32_t hit = hits; hit != 0; hit &= hit - 1)
          p.gather->add(w.shaft, p.instances[leaf.first + lowest_bit(hit)], *w.s);
        break;
      }
      for (uint32_t hit = hits; hit != 0; hit &= hit - 1)
        prefetch_line(&p.instances[leaf.first + lowest_bit(hit)]);
      w.push(kInstancesItem, leaf.first, hits);
      break;
    }
    case kInstancesItem:  // deferred walks only
      for (uint32_t hit = static_cast<uint32_t>(top >> 2) & 15u; hit != 0; hit &= hit - 1) {
        if (!visit(index + lowest_bit(hit))) return false;
      }
      break;
  }
  return true;
}

// One step of a walk (precondition: w.top > 0): its top item, and in a deferred walk the
// nodes that come next (the upper levels of the tree stay in the caches; a walk waits for
// its leaves and instance records, not for its nodes). False when the walk is over: no item
// left, or the product fell below the cut.
template <bool kDeferred>
PCSO_INTERNAL_ALWAYS_INLINE bool walk_step(const WalkParams& p, Walk& w) {
  do {
    if (!walk_item<kDeferred>(p, w)) return false;
  } while (kDeferred && w.top > 0 && (w.item[w.top - 1] & 3u) == kNodeItem);
  return w.top > 0;
}

// The answer of a walk that is over (its flags in w.flags).
inline float walk_answer(Walk& w) {
  if (!w.met_any) w.flags |= IMP_FLAG_CULLED;
  return clamp01(w.visibility);
}

// Takes `w` to its end and returns its answer.
template <bool kDeferred>
inline float finish_walk(const WalkParams& p, Walk& w) {
  while (w.top > 0 && walk_step<kDeferred>(p, w)) {
  }
  return walk_answer(w);
}

// How many walks a batch takes in turn: enough that the other walks' steps cover a miss to
// memory, few enough that their stacks and records stay in the first-level cache.
constexpr uint32_t kWalksInFlight = 8;
// Scenes from this many instances on: below, the nodes, leaves and records stay in the
// caches, and a walk alone (fewer steps, no prefetches) is cheaper.
constexpr size_t kDeferredScene = 4096;

// Walks shafts[order[k]] (order: null for 0 .. count - 1) and hands each answer to
// `answer(index, visibility, w)` as its walk ends (with `gather`, the instances met go there
// instead, and the answers come from it): through a large scene kWalksInFlight walks at a
// time, else one after another.
template <class Answer>
void walk_batch(const imp_scene& scene, const QueryParams& q, const imp_shaft* shafts,
                const uint32_t* order, size_t count, bool variance, InstanceBatch* gather,
                Answer&& answer) {
  const WalkParams p = walk_params(scene, q, variance, gather);
  auto shaft_at = [&](size_t k) { return order != nullptr ? size_t(order[k]) : k; };
  if (scene.instances.size() < kDeferredScene || count < 2) {
    Walk w;
    for (size_t k = 0; k < count; ++k) {
      start_walk(scene, shafts[shaft_at(k)], shaft_at(k), w);
      answer(w.shaft, finish_walk<false>(p, w), w);
    }
    return;
  }
  Walk walks[kWalksInFlight];
  const size_t first = std::min<size_t>(count, kWalksInFlight);
  for (size_t k = 0; k < first; ++k) start_walk(scene, shafts[shaft_at(k)], shaft_at(k), walks[k]);
  // Each walk one step in turn; a walk that ends gives its place to the next shaft.
  for (size_t next = first; next < count;) {
    for (uint32_t k = 0; k < kWalksInFlight && next < count; ++k) {
      Walk& w = walks[k];
      if (walk_step<true>(p, w)) continue;
      answer(w.shaft, walk_answer(w), w);
      if (next + kWalksInFlight < count) {
        const imp_shaft& ahead = shafts[shaft_at(next + kWalksInFlight)];
        prefetch_two_lines(&ahead, &ahead.reserved[2]);
      }
      start_walk(scene, shafts[shaft_at(next)], shaft_at(next), w);
      ++next;
    }
  }
  for (size_t k = 0; k < first; ++k)
    answer(walks[k].shaft, finish_walk<true>(p, walks[k]), walks[k]);
}

// One shaft's visibility through the scene, walked alone. `variance` (may be null):
// receives the variance of the answer for the sigma query.
inline float scene_visibility(const imp_scene& scene, const QueryParams& q, const imp_shaft& s,
                              uint32_t& flags, float* variance = nullptr) {
  const WalkParams p = walk_params(scene, q, variance != nullptr);
  Walk w;
  start_walk(scene, s, 0, w);
  const float visibility = finish_walk<false>(p, w);
  flags |= w.flags;
  if (variance != nullptr) *variance = w.variance;
  return visibility;
}

}  // namespace
}  // namespace impostor::detail

using impostor::detail::guarded;
using impostor::detail::Instance;
using impostor::detail::Placement;
using impostor::detail::QueryParams;

extern "C" imp_result imp_scene_create(imp_scene** out_scene) {
  if (out_scene == nullptr) return IMP_ERROR_INVALID_ARGUMENT;
  *out_scene = nullptr;
  return guarded([&] {
    *out_scene = new imp_scene();
    return IMP_OK;
  });
}

extern "C" void imp_scene_destroy(imp_scene* scene) {
  delete scene;
}

extern "C" uint32_t imp_scene_instance_count(const imp_scene* scene) {
  return scene != nullptr ? static_cast<uint32_t>(scene->instances.size()) : 0u;
}

extern "C" imp_result imp_scene_add_instance(imp_scene* scene, const imp_asset* asset,
                                             const float xform[12], uint32_t* instance_id) {
  if (scene == nullptr || asset == nullptr || xform == nullptr) return IMP_ERROR_INVALID_ARGUMENT;
  if (scene->instances.size() >= UINT32_MAX) return IMP_ERROR_LIMIT;
  double a[3][3], t[3], largest = 0.0;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      a[i][j] = xform[4 * i + j];
      if (!std::isfinite(a[i][j])) return IMP_ERROR_INVALID_ARGUMENT;
      largest = std::fmax(largest, std::fabs(a[i][j]));
    }
    t[i] = xform[4 * i + 3];
    if (!std::isfinite(t[i])) return IMP_ERROR_INVALID_ARGUMENT;
  }
  const double det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
                     a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
                     a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
  if (!(std::fabs(det) > 1e-12 * largest * largest * largest)) return IMP_ERROR_INVALID_ARGUMENT;
  double inv[3][3];
  inv[0][0] = (a[1][1] * a[2][2] - a[1][2] * a[2][1]) / det;
  inv[0][1] = (a[0][2] * a[2][1] - a[0][1] * a[2][2]) / det;
  inv[0][2] = (a[0][1] * a[1][2] - a[0][2] * a[1][1]) / det;
  inv[1][0] = (a[1][2] * a[2][0] - a[1][0] * a[2][2]) / det;
  inv[1][1] = (a[0][0] * a[2][2] - a[0][2] * a[2][0]) / det;
  inv[1][2] = (a[0][2] * a[1][0] - a[0][0] * a[1][2]) / det;
  inv[2][0] = (a[1][0] * a[2][1] - a[1][1] * a[2][0]) / det;
  inv[2][1] = (a[0][1] * a[2][0] - a[0][0] * a[2][1]) / det;
  inv[2][2] = (a[0][0] * a[1][1] - a[0][1] * a[1][0]) / det;

  Instance inst{};
  Placement place{};  // zeroes the padding lanes of the world box
  inst.asset = asset;
  place.mask = IMP_MASK_ALL;
  place.id = static_cast<uint32_t>(scene->instances.size());
  for (int i = 0; i < 3; ++i) {
    double translation = 0.0;
    for (int j = 0; j < 3; ++j) {
      inst.inv[4 * i + j] = static_cast<float>(inv[i][j]);
      translation -= inv[i][j] * t[j];
    }
    inst.inv[4 * i + 3] = static_cast<float>(translation);
  }
  // Largest singular value of A^-1 = sqrt of the largest eigenvalue of A^-T A^-1, padded
  // by a hair so that float rounding never makes the culling envelope too small.
  double gram[3][3];
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      gram[i][j] = inv[0][i] * inv[0][j] + inv[1][i] * inv[1][j] + inv[2][i] * inv[2][j];
    }
  }
  const double sigma_max =
      std::sqrt(std::fmax(0.0, impostor::detail::largest_symmetric_eigenvalue(gram)));
  inst.envelope_scale = static_cast<float>(sigma_max * (1.0 + 1e-5));
  inst.footprint_area_scale = static_cast<float>(1.0 / std::fabs(det));

  // World box: the box of the transformed polytope that bounds the mesh (object_bound.h),
  // inside the box of the 8 transformed corners of the object box (the whole box when the
  // polytope is degenerate). The polytope touches every face of the object box, so under an
  // axis-aligned A both are the same box.
  impostor::detail::Point3d corners[8];
  for (int corner = 0; corner < 8; ++corner) {
    for (int i = 0; i < 3; ++i)
      corners[corner][i] = (corner >> i) & 1 ? asset->bbox_max[i] : asset->bbox_min[i];
  }
  double lo[3], hi[3];
  impostor::detail::transformed_bounds(a, t, corners, 8, lo, hi);
  const std::vector<impostor::detail::Point3d>* bound = nullptr;
  try {
    bound = &impostor::detail::object_bound(*asset, 0).vertices;
  } catch (const std::bad_alloc&) {  // out of memory: the corner box, as for no polytope
  }
  if (bound != nullptr && !bound->empty()) {
    double bound_lo[3], bound_hi[3];
    impostor::detail::transformed_bounds(a, t, bound->data(), bound->size(), bound_lo, bound_hi);
    for (int i = 0; i < 3; ++i) {
      lo[i] = std::fmax(lo[i], bound_lo[i]);
      hi[i] = std::fmin(hi[i], bound_hi[i]);
    }
  }
  for (int i = 0; i < 3; ++i) {
    // Round outwards so the float box contains the exact one.
    place.world.lo[i] = std::nextafter(static_cast<float>(lo[i]), -INFINITY);
    place.world.hi[i] = std::nextafter(static_cast<float>(hi[i]), INFINITY);
  }
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(place.world.lo[i]) || !std::isfinite(place.world.hi[i]) ||
        !std::isfinite(inst.inv[4 * i + 3]))
      return IMP_ERROR_INVALID_ARGUMENT;
    place.world.center[i] = 0.5f * (place.world.lo[i] + place.world.hi[i]);
  }
  if (!std::isfinite(inst.envelope_scale) || !std::isfinite(inst.footprint_area_scale))
    return IMP_ERROR_INVALID_ARGUMENT;

  return guarded([&] {
    const size_t before = scene->instances.size();
    try {
      scene->instances.push_back(inst);
      scene->placements.push_back(place);
      scene->slot.push_back(place.id);
    } catch (...) {  // the scene as it was (shrinking allocates nothing)
      scene->instances.resize(before);
      scene->placements.resize(before);
      scene->slot.resize(before);
      throw;
    }
    scene->committed = false;
    if (instance_id != nullptr) *instance_id = place.id;
    return IMP_OK;
  });
}

extern "C" imp_result imp_scene_set_instance_mask(imp_scene* scene, uint32_t instance,
                                                  uint32_t mask) {
  if (scene == nullptr) return IMP_ERROR_INVALID_ARGUMENT;
  if (instance >= scene->instances.size()) return IMP_ERROR_OUT_OF_RANGE;
  scene->placements[scene->slot[instance]].mask = mask;
  scene->committed = false;
  return IMP_OK;
}

extern "C" imp_result imp_scene_commit(imp_scene* scene) {
  if (scene == nullptr) return IMP_ERROR_INVALID_ARGUMENT;
  if (scene->committed) return IMP_OK;
  return guarded([&] {
    // The tree of the boxes in id order, whatever order earlier commits left: the same
    // instances give the same tree.
    const size_t count = scene->instances.size();
    std::vector<impostor::detail::BvhBox> boxes(count);
    for (size_t id = 0; id < count; ++id) {
      const Placement& place = scene->placements[scene->slot[id]];
      for (int k = 0; k < 3; ++k) {
        boxes[id].lo[k] = place.world.lo[k];
        boxes[id].hi[k] = place.world.hi[k];
      }
    }
    impostor::detail::BvhWide bvh = impostor::detail::widen_bvh(
        impostor::detail::build_bvh(boxes.data(), static_cast<uint32_t>(count)));
    std::vector<Instance> instances(count);
    std::vector<Placement> placements(count);
    std::vector<uint32_t> slot(count);
    for (size_t k = 0; k < count; ++k) {
      instances[k] = scene->instances[scene->slot[bvh.order[k]]];
      placements[k] = scene->placements[scene->slot[bvh.order[k]]];
      slot[bvh.order[k]] = static_cast<uint32_t>(k);
    }
    bvh.order = std::vector<uint32_t>();  // the leaves index `instances` directly now
    // Children come after their parent: one backward pass ORs the masks up.
    std::vector<std::array<uint32_t, impostor::detail::kBvhWidth>> masks(bvh.nodes.size());
    for (size_t i = bvh.nodes.size(); i-- > 0;) {
      const impostor::detail::BvhWideNode& n = bvh.nodes[i];
      for (uint32_t c = 0; c < n.children; ++c) {
        if (n.count[c] == 0) {
          for (uint32_t m : masks[n.first[c]]) masks[i][c] |= m;
        } else {
          for (uint32_t k = n.first[c]; k < n.first[c] + n.count[c]; ++k)
            masks[i][c] |= placements[k].mask;
        }
      }
    }
    std::vector<impostor::detail::LeafBlock> leaves;
    for (impostor::detail::BvhWideNode& n : bvh.nodes) {
      for (uint32_t c = 0; c < n.children; ++c) {
        if (n.count[c] == 0) continue;
        impostor::detail::LeafBlock leaf{};  // unused lanes: empty boxes and masks
        leaf.first = n.first[c];
        leaf.count = n.count[c];
        for (uint32_t k = 0; k < leaf.count; ++k) {
          const Placement& place = placements[leaf.first + k];
          for (int axis = 0; axis < 3; ++axis) {
            leaf.lo[axis][k] = place.world.lo[axis];
            leaf.hi[axis][k] = place.world.hi[axis];
          }
          leaf.mask[k] = place.mask;
          if (place.mask != 0) leaf.live |= 1u << k;
        }
        n.first[c] = static_cast<uint32_t>(leaves.size());
        leaves.push_back(leaf);
      }
    }
    scene->instances = std::move(instances);
    scene->placements = std::move(placements);
    scene->slot = std::move(slot);
    scene->leaves = std::move(leaves);
    scene->bvh = std::move(bvh);
    scene->masks = std::move(masks);
    scene->committed = true;
    return IMP_OK;
  });
}

extern "C" imp_result imp_scene_query(const imp_scene* scene, const imp_query_config* config,
                                      const imp_shaft* shaft, float* visibility, uint32_t* flags) {
  if (scene == nullptr || shaft == nullptr || visibility == nullptr)
    return IMP_ERROR_INVALID_ARGUMENT;
  if (!scene->committed) return IMP_ERROR_SCENE_NOT_COMMITTED;
  return guarded([&] {
    QueryParams q;
    if (imp_result r = resolve_query_config(config, q); r != IMP_OK) return r;
    uint32_t f = 0;
    *visibility = impostor::detail::scene_visibility(*scene, q, *shaft, f);
    if (flags != nullptr) *flags = f;
    return IMP_OK;
  });
}

extern "C" imp_result imp_scene_query_batch(const imp_scene* scene, const imp_query_config* config,
                                            const imp_shaft* shafts, size_t count,
                                            float* visibility, uint32_t* flags) {
  return imp_scene_query_batch_sigma(scene, config, shafts, count, visibility, flags, nullptr);
}

namespace {

// A batch is taken in a coherent order (coherent_order.h) when it has at least
// kCoherentBatch shafts and the scene at least kCoherentScene instances (below that the
// scene's nodes and records stay in the caches anyway, and the sort would cost more than it
// saves), in chunks of kCoherentChunk shafts (bounding the sort's buffers to 1 MiB).
constexpr size_t kCoherentBatch = 256;
constexpr size_t kCoherentScene = 4096;
constexpr size_t kCoherentChunk = size_t(1) << 16;
// Batches of at least this many shafts gather their instances (InstanceBatch), when they may.
constexpr size_t kGatherBatch = 16;

// The box of every instance of a committed scene with instances.
void scene_bounds(const imp_scene& scene, float lo[3], float hi[3]) {
  const impostor::detail::BvhWideNode& root = scene.bvh.nodes[0];
  for (int a = 0; a < 3; ++a) {
    lo[a] = root.lo[a][0];
    hi[a] = root.hi[a][0];
    for (uint32_t c = 1; c < root.children; ++c) {
      lo[a] = std::min(lo[a], root.lo[a][c]);
      hi[a] = std::max(hi[a], root.hi[a][c]);
    }
  }
}

// sigma from the variance a sigma scene query carried (finite, >= 0).
float scene_sigma(float variance) {
  const float sigma = variance > 0.0f ? std::sqrt(variance) : 0.0f;
  return std::isfinite(sigma) ? sigma : 0.0f;
}

}  // namespace

extern "C" imp_result imp_scene_query_sigma(const imp_scene* scene, const imp_query_config* config,
                                            const imp_shaft* shaft, float* visibility,
                                            uint32_t* flags, float* sigma) {
  if (shaft == nullptr || visibility == nullptr) return IMP_ERROR_INVALID_ARGUMENT;
  return imp_scene_query_batch_sigma(scene, config, shaft, 1, visibility, flags, sigma);
}

extern "C" imp_result imp_scene_query_batch_sigma(const imp_scene* scene,
                                                  const imp_query_config* config,
                                                  const imp_shaft* shafts, size_t count,
                                                  float* visibility, uint32_t* flags,
                                                  float* sigma) {
  if (scene == nullptr || (count > 0 && (shafts == nullptr || visibility == nullptr)))
    return IMP_ERROR_INVALID_ARGUMENT;
  if (!scene->committed) return IMP_ERROR_SCENE_NOT_COMMITTED;
  return guarded([&] {
    QueryParams q;
    if (imp_result r = resolve_query_config(config, q); r != IMP_OK) return r;
    auto answer = [&](size_t i, float v, const impostor::detail::Walk& w) {
      visibility[i] = v;
      if (flags != nullptr) flags[i] = w.flags;
      if (sigma != nullptr) sigma[i] = scene_sigma(w.variance);
    };
    // Large batches through large scenes in chunks, each in the Morton order of the shafts'
    // origins: neighbours in that order walk mostly the same nodes and instance records.
    const bool coherent = count >= kCoherentBatch && scene->instances.size() >= kCoherentScene;
    float lo[3], hi[3];
    if (coherent) scene_bounds(*scene, lo, hi);
    // Without sigma, batches gather their instances for the asset's batch query
    // (InstanceBatch).
    const bool gather = sigma == nullptr && count >= kGatherBatch;
    for (size_t start = 0; start < count; start += kCoherentChunk) {
      const uint32_t n = static_cast<uint32_t>(std::min(count - start, kCoherentChunk));
      const imp_shaft* chunk = shafts + start;
      std::vector<uint32_t> order;
      if (coherent && n >= kCoherentBatch) order = impostor::detail::morton_order(chunk, n, lo, hi);
      const uint32_t* in_order = order.empty() ? nullptr : order.data();
      if (!gather) {
        impostor::detail::walk_batch(
            *scene, q, chunk, in_order, n, sigma != nullptr, nullptr,
            [&](size_t k, float v, const impostor::detail::Walk& w) { answer(start + k, v, w); });
        continue;
      }
      impostor::detail::InstanceBatch instances(config, q.min_visibility, n);
      impostor::detail::walk_batch(*scene, q, chunk, in_order, n, false, &instances,
                                   [](size_t, float, const impostor::detail::Walk&) {});
      instances.flush();
      for (uint32_t k = 0; k < n; ++k) {
        visibility[start + k] = instances.visibility(k);
        if (flags != nullptr) flags[start + k] = instances.flags(k);
      }
    }
    return IMP_OK;
  });
}
