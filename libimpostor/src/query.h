// The shaft query against one impostor in its object space (DESIGN.md section 1, "Query
// against one impostor"), shared by asset and scene queries.
#pragma once

#include <cstdint>

#include "asset.h"

namespace impostor::detail {

// imp_query_config, checked and resolved once per call (or per batch).
struct QueryParams {
  float threshold;
  bool level_by_envelope;
  bool fallback_unoccluded;
  uint32_t fallback_plane_count;  // 1 .. kMaxFallbackPlanes
  bool wide_clamp_top;
};

constexpr uint32_t kMaxFallbackPlanes = 8;

// IMP_OK, or IMP_ERROR_INVALID_ARGUMENT for a config outside its documented ranges.
imp_result resolve_query_config(const imp_query_config* config, QueryParams& params);

// Occlusion in [0, 1] of `shaft` (object space, invariants of imp_shaft assumed) by `asset`;
// ORs the reliability flags of this impostor into `flags`.
float occlusion(const imp_asset& asset, const QueryParams& params, const imp_shaft& shaft,
                uint32_t& flags);

// Does the centre line of `s`, within [t0, t1], meet the box [lo, hi] grown on every side by
// the envelope's diameter 2 r(t*), t* = dot(center - o, d) clamped to [t0, t1]? (The
// paper's Minkowski cull.) Writes the grown box.
inline bool grown_box_hit(const float lo_in[3], const float hi_in[3], const float center[3],
                          const imp_shaft& s, float lo[3], float hi[3]) {
  const float* o = s.origin;
  const float* d = s.dir;
  float t_star = (center[0] - o[0]) * d[0] + (center[1] - o[1]) * d[1] + (center[2] - o[2]) * d[2];
  t_star = t_star < s.t0 ? s.t0 : (t_star > s.t1 ? s.t1 : t_star);
  const float r = s.r0 + s.k * t_star;
  const float grow = r > 0.0f ? 2.0f * r : 0.0f;
  float t_near = s.t0, t_far = s.t1;
  bool hit = true;
  for (int i = 0; i < 3; ++i) {
    lo[i] = lo_in[i] - grow;
    hi[i] = hi_in[i] + grow;
    if (d[i] != 0.0f) {
      const float inv = 1.0f / d[i];
      const float ta = (lo[i] - o[i]) * inv, tb = (hi[i] - o[i]) * inv;
      const float t_min = ta < tb ? ta : tb, t_max = ta < tb ? tb : ta;
      t_near = t_min > t_near ? t_min : t_near;
      t_far = t_max < t_far ? t_max : t_far;
    } else if (o[i] < lo[i] || o[i] > hi[i]) {
      hit = false;
    }
  }
  return hit && t_near <= t_far;
}

// [0, 1], NaN -> 0: the last line of defence for hand-made shafts and odd payloads.
inline float clamp01(float x) {
  return x > 0.0f ? (x < 1.0f ? x : 1.0f) : 0.0f;
}

}  // namespace impostor::detail
