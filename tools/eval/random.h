// The evaluation's own random numbers: xoshiro256** seeded through splitmix64, so that query
// sets, references and Monte Carlo runs are the same on every platform and standard library
// (the <random> distributions are implementation-defined), and a per-query stream can be
// derived from (seed, query index) whatever the thread count.
#pragma once

#include <cmath>
#include <cstdint>

#include "vec3.h"

namespace pcso::eval {

inline uint64_t splitmix64(uint64_t& state) {
  uint64_t z = (state += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

// A stream id from a seed and up to two indices (query number, purpose).
inline uint64_t stream_seed(uint64_t seed, uint64_t a, uint64_t b = 0) {
  uint64_t s = seed ^ 0x243f6a8885a308d3ull;
  uint64_t h = splitmix64(s);
  s = h ^ (a * 0x9e3779b97f4a7c15ull);
  h = splitmix64(s);
  s = h ^ (b * 0xc2b2ae3d27d4eb4full);
  return splitmix64(s);
}

class Rng {
 public:
  explicit Rng(uint64_t seed) {
    for (uint64_t& w : s_) w = splitmix64(seed);
  }

  uint64_t next() {
    const uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }

  // Uniform in [0, 1), 53 bits.
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Log-uniform in [lo, hi], lo > 0.
  double log_uniform(double lo, double hi) { return std::exp(uniform(std::log(lo), std::log(hi))); }
  // Uniform index in [0, n), n > 0.
  uint64_t index(uint64_t n) { return static_cast<uint64_t>(uniform() * static_cast<double>(n)); }

 private:
  static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  uint64_t s_[4];
};

constexpr double kPi = 3.14159265358979323846;

// The volume-preserving map of the unit cube onto the unit ball: radius cbrt(u0), z = 1 - 2 u1,
// azimuth 2 pi u2. Strata of the cube become strata of equal volume in the ball.
inline Vec3 cube_to_ball(double u0, double u1, double u2) {
  const double r = std::cbrt(u0);
  const double z = 1.0 - 2.0 * u1;
  const double s = std::sqrt(std::fmax(0.0, 1.0 - z * z));
  const double phi = 2.0 * kPi * u2;
  return {r * s * std::cos(phi), r * s * std::sin(phi), r * z};
}

// Uniform in the unit ball by rejection (cheaper than the map for plain Monte Carlo).
inline Vec3 uniform_in_ball(Rng& rng) {
  for (;;) {
    const Vec3 p{2 * rng.uniform() - 1, 2 * rng.uniform() - 1, 2 * rng.uniform() - 1};
    if (dot(p, p) <= 1.0) return p;
  }
}

inline Vec3 uniform_on_sphere(Rng& rng) {
  const double z = 1.0 - 2.0 * rng.uniform();
  const double s = std::sqrt(std::fmax(0.0, 1.0 - z * z));
  const double phi = 2.0 * kPi * rng.uniform();
  return {s * std::cos(phi), s * std::sin(phi), z};
}

}  // namespace pcso::eval
