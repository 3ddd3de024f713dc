// Deterministic query sets around a mesh, in the regimes of docs/results.md ("How we measure").
//
// Every query's centre line is aimed through the mesh's bounding box (at a point of the mesh's
// surface or a uniform point of the box, half and half) so that most queries are interesting;
// `pcso eval` reports the share that the impostor still culls trivially. Distances are in
// units of h, half the bounding box's diagonal, measured from the box to the nearest point of
// an end's ball. The half-angle of a shaft is the angular half-width of its ray directions,
// atan((ra + rb) / D) for centre distance D (0 for p2p, atan(rb / D) for p2c).
//
// | regime  | ends (distance from the box)        | half-angle          | kinds         |
// |---------|-------------------------------------|---------------------|---------------|
// | far     | both in [1, 3] h                    | log-uniform 0.5-10  | p2p, p2c, c2c |
// | near    | a in [0.02, 1] h, b in [1, 3] h     | log-uniform 0.5-10  | p2p, p2c, c2c |
// | contact | a on the surface (1e-3 h above it), | log-uniform 0.5-10  | p2p, p2c, c2c |
// |         | b in [1, 3] h; half aimed across the |                    |               |
// |         | object, half uniform outwards       |                     |               |
// | narrow  | both in [0.25, 2] h                 | log-uniform 0.1-2   | p2c, c2c      |
// | medium  | both in [0.25, 2] h                 | uniform 2-10        | p2c, c2c      |
// | wide    | both in [0.25, 2] h                 | uniform 10-30       | p2c, c2c      |
// | grazing | both in [1, 3] h, centre line within | log-uniform 0.25-5 | p2p, p2c, c2c |
// |         | 1e-3 h of a silhouette point         |                     |               |
// | in-box  | a uniform in the box (under a canopy, | log-uniform 0.5-10 | p2p, p2c, c2c |
// |         | between parts, or in a solid), b in  |                     |               |
// |         | [1, 3] h; half aimed, half uniform   |                     |               |
//
// The split of c2c's total radius between the balls is uniform in [0.2, 0.8] (near: A takes
// 5-30 %, contact and in-box: 2-10 %). Balls never reach into the box except in `contact`,
// where A is a cluster of surface points centred 1.5 ra above the surface, and `in-box`.
// Inside/outside the reliable domain is not generated but read from libimpostor's flags over all of
// these.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "ground_truth.h"
#include "mesh.h"
#include "shaft_query.h"

namespace pcso::eval {

// (in_box last: each regime's queries come from a stream of its own, seeded by its value.)
enum class Regime : uint8_t { far, near, contact, narrow, medium, wide, grazing, in_box };
constexpr int kRegimeCount = 8;

const char* regime_name(Regime r);
// The regime named `name` (regime_name's spelling); nullopt for anything else.
std::optional<Regime> regime_from_name(const std::string& name);
// A short description for tables ("both ends > h from the box, 0.5-10 deg").
const char* regime_description(Regime r);
// Whether the generators make queries of this kind in this regime (cone-angle regimes have
// no p2p: a ray has no angle).
bool regime_has_kind(Regime r, Kind k);

struct Query {
  ShaftQuery shaft;
  Regime regime = Regime::far;
  double half_angle_deg = 0;  // see the header comment
  double distance_a = 0;      // from the box to ball A's nearest point, in units of h (0: inside)
  double distance_b = 0;
};

struct QuerySetOptions {
  uint32_t per_group = 200;  // queries per regime and kind
  uint64_t seed = 1;
  std::vector<Regime> regimes = {Regime::far,    Regime::near, Regime::contact, Regime::narrow,
                                 Regime::medium, Regime::wide, Regime::grazing, Regime::in_box};
  // Overrides of the half-angle range (degrees) of every regime when > 0 (used to declare
  // the shaft sizes a scene needs, `--max-cone-angle`).
  double min_half_angle_deg = 0, max_half_angle_deg = 0;
};

// The queries, grouped by regime then kind (in the order of options.regimes and Kind),
// per_group of each. `gt` finds silhouettes for the grazing regime. Deterministic in the
// mesh and the options.
std::vector<Query> generate_queries(const Mesh& mesh, const GroundTruth& gt,
                                    const QuerySetOptions& options);

}  // namespace pcso::eval
