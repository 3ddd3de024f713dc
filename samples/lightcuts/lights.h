// The lights of the lightcuts sample: an environment (a procedural sky with a sun) sampled
// into directional lights, and indirect light as virtual point lights (VPLs) traced from them.
//
// Units. A directional light carries the irradiance E it gives a surface facing it; its
// contribution to radiance at x is f(wi, wo) cos(theta_x) E V. A VPL is a cosine emitter on a
// surface: radiant intensity I cos(theta_l) along directions at angle theta_l to its normal,
// I = Phi albedo / pi for the flux Phi its light path carried; its contribution is
// f cos(theta_x) I cos(theta_l) / max(d^2, d_min^2) V (the clamp d_min is the usual bias of
// instant radiosity against the 1/d^2 spikes near a VPL, the same in every mode and in the
// brute-force reference).
#pragma once

#include <cstdint>
#include <vector>

#include "color.h"
#include "vec3.h"

namespace pcso::lightcuts {

// A clear-sky environment: a sky dome whose radiance blends from `horizon` to `zenith` with
// elevation (nothing below the horizon), plus a sun disk of half-angle `sun_half_angle`
// (radians) giving irradiance `sun_irradiance` to a surface facing it.
struct Sky {
  Vec3 sun_direction = normalize(Vec3{-0.45, 0.75, 0.5});  // unit, towards the sun
  double sun_half_angle = 0.05;                            // about 2.9 degrees: soft shadows
  Rgb sun_irradiance{2.4, 2.2, 1.9};
  Rgb zenith{0.18, 0.30, 0.62};
  Rgb horizon{0.55, 0.65, 0.80};

  // Radiance of the sky dome (not the sun) in unit direction `dir`; 0 below the horizon.
  Rgb radiance(Vec3 dir) const;
  // What a camera ray that misses everything sees (the dome, and the sun disk's radiance).
  Rgb background(Vec3 dir) const;
};

struct DirectionalLight {
  Vec3 direction;  // unit, from the scene towards the light
  Rgb irradiance;  // on a surface facing the light
  // Which part of the environment it samples (0 the dome, 1 the sun): the light tree keeps
  // the parts apart, so that no cluster mixes the sun with a patch of sky (a cluster's shaft
  // covers its cone of directions, which would smear the sun's sharp visibility).
  uint32_t source = 0;
};

struct PointLight {  // a VPL
  Vec3 position;
  Vec3 normal;    // unit; it emits into the hemisphere of its normal
  Rgb intensity;  // radiant intensity along the normal (W/sr): Phi albedo / pi
};

struct LightSet {
  std::vector<DirectionalLight> directional;
  std::vector<PointLight> vpls;
  double clamp_distance = 0.25;  // d_min of the VPLs' 1/d^2 (scene units)

  size_t size() const { return directional.size() + vpls.size(); }
};

// `sky_count` directional lights for the dome (a jittered stratified grid carried onto the
// upper hemisphere by the concentric map, uniform in solid angle, each carrying the dome's
// radiance times its solid angle 2 pi / sky_count) and `sun_count` for the sun disk (uniform
// over its cone, sun_irradiance / sun_count each). Deterministic for a seed.
std::vector<DirectionalLight> environment_lights(const Sky& sky, uint32_t sky_count,
                                                 uint32_t sun_count, uint64_t seed);

}  // namespace pcso::lightcuts
