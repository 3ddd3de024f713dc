// The shaft constructors against the straightforward construction (every field in double,
// rounded once, then the full imp_shaft_check), bit for bit and refusal for refusal, and the
// ball-pair queries (imp_asset_query_spheres, imp_scene_query_spheres) against the
// constructors followed by the batch calls, on random inputs with degenerate ones among them:
// coincident ends, zero and -0 radii, negative, NaN and infinite values, huge and tiny
// coordinates and radii. The asset is a golden file (tests/golden/), so the suite needs
// libimpostor alone.
#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "impostor/impostor.h"
#include "impostor/impostor.hpp"

namespace {

uint32_t bits(float f) {
  uint32_t u;
  std::memcpy(&u, &f, sizeof u);
  return u;
}

// The frustum between two balls computed the plain way: canonical order, every field in
// double from the float inputs and rounded once, and the result refused when
// imp_shaft_check refuses it. The constructors must agree with it on every input.
imp_result plain_sphere_to_sphere(const float a_in[3], float ra_in, const float b_in[3],
                                  float rb_in, imp_shaft* out) {
  std::memset(out, 0, sizeof *out);
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(a_in[i]) || !std::isfinite(b_in[i])) return IMP_ERROR_INVALID_ARGUMENT;
  }
  if (!std::isfinite(ra_in) || !std::isfinite(rb_in) || ra_in < 0 || rb_in < 0)
    return IMP_ERROR_INVALID_ARGUMENT;
  bool keep = ra_in < rb_in;
  if (ra_in == rb_in) {
    keep = true;
    for (int i = 0; i < 3; ++i) {
      if (a_in[i] != b_in[i]) {
        keep = a_in[i] < b_in[i];
        break;
      }
    }
  }
  const float* a = keep ? a_in : b_in;
  const float* b = keep ? b_in : a_in;
  const double ra = keep ? ra_in : rb_in, rb = keep ? rb_in : ra_in;
  const double e[3] = {double(b[0]) - a[0], double(b[1]) - a[1], double(b[2]) - a[2]};
  const double D = std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
  if (!(D > 0.0)) return IMP_ERROR_INVALID_ARGUMENT;
  imp_shaft s;
  std::memset(&s, 0, sizeof s);
  for (int i = 0; i < 3; ++i) {
    s.origin[i] = a[i];
    s.dir[i] = float(e[i] / D);
  }
  s.t1 = float(D);
  s.r0 = float(ra);
  s.k = float((rb - ra) / D);
  s.c0 = float(ra * ra);
  s.c1 = float(-2.0 * ra * ra / D);
  s.c2 = float((ra * ra + rb * rb) / (D * D));
  if (imp_shaft_check(&s) != IMP_OK) return IMP_ERROR_INVALID_ARGUMENT;
  *out = s;
  return IMP_OK;
}

// The shaft of a ball pair by the constructor of its kind (the radii choose it).
imp_result kind_constructor(const float* a, float ra, const float* b, float rb, imp_shaft* out) {
  if (ra == 0.0f && rb == 0.0f) return imp_shaft_point_to_point(a, b, out);
  if (ra == 0.0f) return imp_shaft_point_to_sphere(a, b, rb, out);
  if (rb == 0.0f) return imp_shaft_point_to_sphere(b, a, ra, out);
  return imp_shaft_sphere_to_sphere(a, ra, b, rb, out);
}

// Random ball pairs: most of them around a box of half-size `size` at the origin (so that
// queries meet the impostor), the rest from the edges of float: huge and tiny coordinates
// and radii, coincident and nearly coincident ends, -0, negative, NaN and infinite values.
struct BallPairs {
  std::vector<float> a, b, ra, rb;
  size_t size() const { return ra.size(); }
};

float edge_value(std::mt19937& rng) {
  const float values[] = {0.0f,
                          -0.0f,
                          1.0f,
                          -1.0f,
                          1e-30f,
                          1e-38f,
                          std::numeric_limits<float>::denorm_min(),
                          1e-20f,
                          1e20f,
                          1e30f,
                          3e38f,
                          -3e38f,
                          std::numeric_limits<float>::max(),
                          std::numeric_limits<float>::infinity(),
                          -std::numeric_limits<float>::infinity(),
                          std::numeric_limits<float>::quiet_NaN()};
  std::uniform_int_distribution<size_t> pick(0, std::size(values) - 1);
  std::uniform_real_distribution<float> scale(0.5f, 2.0f);
  const float v = values[pick(rng)];
  return rng() % 2 ? v : v * scale(rng);
}

BallPairs random_pairs(size_t count, float size, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> pos(-3 * size, 3 * size), radius(0.0f, size);
  std::uniform_int_distribution<int> kind(0, 99);
  BallPairs p;
  for (size_t i = 0; i < count; ++i) {
    float a[3], b[3], ra = radius(rng), rb = radius(rng);
    for (int j = 0; j < 3; ++j) a[j] = pos(rng), b[j] = pos(rng);
    const int k = kind(rng);
    if (k < 10) ra = 0.0f;                  // cones from a
    if (k >= 10 && k < 20) rb = 0.0f;       // cones from b
    if (k >= 20 && k < 30) ra = rb = 0.0f;  // rays
    if (k >= 30 && k < 35) rb = ra;         // cylinders (ties broken by the centres)
    if (k == 35) ra = -0.0f;                // -0 counts as 0
    if (k == 36) ra = rb = -0.0f;
    if (k == 37) std::memcpy(b, a, sizeof b);                                   // coincident ends
    if (k == 38) b[1] = std::nextafter(a[1], 1e30f), b[0] = a[0], b[2] = a[2];  // 1 ulp apart
    if (k == 39) ra = 1e-30f, rb = 1e-25f;  // tiny balls far apart: c2 underflows
    if (k == 40) {                          // huge coordinates
      for (int j = 0; j < 3; ++j) a[j] *= 1e36f, b[j] *= -1e36f;
    }
    if (k == 41) {  // tiny coordinates and radii
      for (int j = 0; j < 3; ++j) a[j] *= 1e-40f, b[j] *= 1e-40f;
      ra *= 1e-40f, rb *= 1e-42f;
    }
    if (k == 42) ra = 3e38f, rb *= 1e20f;  // radii whose squares overflow float
    if (k >= 43 && k < 50) {               // any field from the edges of float
      float* fields[8] = {&a[0], &a[1], &a[2], &b[0], &b[1], &b[2], &ra, &rb};
      *fields[rng() % 8] = edge_value(rng);
      if (rng() % 2) *fields[rng() % 8] = edge_value(rng);
    }
    p.a.insert(p.a.end(), a, a + 3);
    p.b.insert(p.b.end(), b, b + 3);
    p.ra.push_back(ra);
    p.rb.push_back(rb);
  }
  return p;
}

const impostor::Asset& golden() {
  static const impostor::Asset asset = impostor::Asset::open_file(
      std::string(PCSO_SOURCE_DIR) + "/tests/golden/pcso-v1.0-unorm8.pcso");
  return asset;
}

float golden_size() {
  const imp_asset_info info = golden().info();
  float size = 0.0f;
  for (int i = 0; i < 3; ++i) size = std::fmax(size, info.bbox_max[i] - info.bbox_min[i]);
  return size;
}

TEST(ShaftConstructors, EqualThePlainConstructionBitForBit) {
  const BallPairs p = random_pairs(400000, 1.0f, 3);
  size_t refused = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    const float *a = &p.a[3 * i], *b = &p.b[3 * i];
    imp_shaft want, got, kind;
    const imp_result r_want = plain_sphere_to_sphere(a, p.ra[i], b, p.rb[i], &want);
    std::memset(&got, 0xab, sizeof got);
    const imp_result r_got = imp_shaft_sphere_to_sphere(a, p.ra[i], b, p.rb[i], &got);
    ASSERT_EQ(r_got, r_want) << "pair " << i << ": (" << a[0] << ", " << a[1] << ", " << a[2]
                             << ") r " << p.ra[i] << " to (" << b[0] << ", " << b[1] << ", " << b[2]
                             << ") r " << p.rb[i];
    ASSERT_EQ(std::memcmp(&got, &want, sizeof got), 0) << "pair " << i;  // zeros when refused
    if (r_want != IMP_OK) ++refused;
    // The point constructors are the frustum's special cases (with ra = +0: -0 gives a
    // shaft with r0 = -0).
    if (bits(p.ra[i]) == 0) {
      ASSERT_EQ(imp_shaft_point_to_sphere(a, b, p.rb[i], &kind), r_want);
      ASSERT_EQ(std::memcmp(&kind, &want, sizeof kind), 0);
    }
  }
  // Both outcomes are exercised, refusals past the input checks included.
  EXPECT_GT(refused, p.size() / 50);
  EXPECT_LT(refused, p.size() / 5);
}

// Radii and distances at every power of two from the smallest float to the largest, with a
// few mantissas: the widths pass from normal to subnormal to underflowed to overflowed, and
// the subnormal roundings go both ways.
TEST(ShaftConstructors, EqualThePlainConstructionAcrossTheFloatRange) {
  size_t ok = 0, refused = 0, subnormal = 0;
  for (int i = -149; i < 128; ++i) {
    for (int j = -149; j < 128; ++j) {
      for (float mantissa : {0.75f, 0.618034f, 0.9173f}) {
        for (float ratio : {0.0f, 1.0f, 1.5f, 1e3f}) {
          const float ra = std::ldexp(1.0f, i), rb = ra * ratio, d = std::ldexp(mantissa, j);
          const float a[3] = {0, 0, 0}, b[3] = {d, d * 0.5f, -d};
          imp_shaft want, got;
          const imp_result r = plain_sphere_to_sphere(a, ra, b, rb, &want);
          ASSERT_EQ(imp_shaft_sphere_to_sphere(a, ra, b, rb, &got), r)
              << ra << " " << rb << " " << d;
          ASSERT_EQ(std::memcmp(&got, &want, sizeof got), 0) << ra << " " << rb << " " << d;
          ++(r == IMP_OK ? ok : refused);
          subnormal += r == IMP_OK && std::fpclassify(want.c2) == FP_SUBNORMAL;
        }
      }
    }
  }
  EXPECT_GT(ok, size_t(100000));
  EXPECT_GT(refused, size_t(100000));
  EXPECT_GT(subnormal, size_t(1000));
}

TEST(ShaftConstructors, RefuseWhatImpShaftCheckRefuses) {
  imp_shaft s;
  const float a[3] = {0, 0, 0}, far[3] = {0, 0, 1e30f}, near[3] = {0, 0, 1e-38f};
  // c2 = (ra^2 + rb^2) / D^2 underflows to 0 and w(t1)^2 = ra^2 - 2 ra^2 < 0.
  EXPECT_EQ(imp_shaft_sphere_to_sphere(a, 1e5f, far, 1e5f, &s), IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(plain_sphere_to_sphere(a, 1e5f, far, 1e5f, &s), IMP_ERROR_INVALID_ARGUMENT);
  // k = rb / D overflows float.
  EXPECT_EQ(imp_shaft_point_to_sphere(a, near, 1e10f, &s), IMP_ERROR_INVALID_ARGUMENT);
  // ra^2 overflows float.
  EXPECT_EQ(imp_shaft_sphere_to_sphere(a, 2e19f, far, 2e19f, &s), IMP_ERROR_INVALID_ARGUMENT);
  // End points given inside the output shaft itself.
  imp_shaft inside;
  ASSERT_EQ(imp_shaft_point_to_point(a, far, &inside), IMP_OK);
  const float from[3] = {1, 2, 3};
  std::memcpy(inside.origin, from, sizeof from);
  inside.dir[0] = 4, inside.dir[1] = 2, inside.dir[2] = 3;
  imp_shaft want;
  ASSERT_EQ(imp_shaft_sphere_to_sphere(from, 0.5f, inside.dir, 0.25f, &want), IMP_OK);
  ASSERT_EQ(imp_shaft_sphere_to_sphere(inside.origin, 0.5f, inside.dir, 0.25f, &inside), IMP_OK);
  EXPECT_EQ(std::memcmp(&inside, &want, sizeof want), 0);
}

// What a ball-pair query must give: shafts from the kinds' constructors up to the first one
// that cannot be built, answered by the batch call.
struct Expected {
  size_t bad;  // index of the first pair no constructor builds; count if none
  std::vector<float> visibility;
  std::vector<uint32_t> flags;
};

template <class Batch>
Expected expected(const BallPairs& p, size_t first, size_t count, size_t ra_stride,
                  size_t rb_stride, Batch batch) {
  Expected e{count, {}, {}};
  std::vector<imp_shaft> shafts;
  for (size_t i = 0; i < count; ++i) {
    const size_t j = first + i;
    imp_shaft s;
    if (kind_constructor(&p.a[3 * j], p.ra[first + i * ra_stride], &p.b[3 * j],
                         p.rb[first + i * rb_stride], &s) != IMP_OK) {
      e.bad = i;
      break;
    }
    shafts.push_back(s);
  }
  e.visibility.resize(shafts.size());
  e.flags.resize(shafts.size());
  EXPECT_EQ(batch(shafts.data(), shafts.size(), e.visibility.data(), e.flags.data()), IMP_OK);
  return e;
}

// Runs `spheres` over the pairs from the start, restarting after each refused pair, and
// checks every answer, the refused indices and that nothing past a refusal is written.
template <class Spheres, class Batch>
void check_against_batch(const BallPairs& p, size_t ra_stride, size_t rb_stride, Spheres spheres,
                         Batch batch) {
  constexpr float kUntouched = -7.0f;
  constexpr uint32_t kUntouchedFlags = 0xdeadbeef;
  size_t first = 0, refusals = 0, answered = 0;
  while (first < p.size()) {
    const size_t count = p.size() - first;
    const Expected e = expected(p, first, count, ra_stride, rb_stride, batch);
    std::vector<float> visibility(count, kUntouched);
    std::vector<uint32_t> flags(count, kUntouchedFlags);
    size_t bad = 12345;
    const imp_result r =
        spheres(&p.a[3 * first], &p.ra[first], ra_stride, &p.b[3 * first], &p.rb[first], rb_stride,
                count, visibility.data(), flags.data(), &bad);
    ASSERT_EQ(r, e.bad < count ? IMP_ERROR_INVALID_ARGUMENT : IMP_OK) << "from " << first;
    ASSERT_EQ(bad, e.bad) << "from " << first;
    for (size_t i = 0; i < e.visibility.size(); ++i) {
      ASSERT_EQ(bits(visibility[i]), bits(e.visibility[i])) << "shaft " << first + i;
      ASSERT_EQ(flags[i], e.flags[i]) << "shaft " << first + i;
    }
    for (size_t i = e.visibility.size(); i < count; ++i) {
      ASSERT_EQ(bits(visibility[i]), bits(kUntouched)) << "shaft " << first + i;
      ASSERT_EQ(flags[i], kUntouchedFlags) << "shaft " << first + i;
    }
    answered += e.visibility.size();
    refusals += e.bad < count;
    first += e.bad + 1;
  }
  // Many chunks answered, many refusals met.
  EXPECT_GT(answered, size_t(5000));
  EXPECT_GT(refusals, size_t(5));
}

TEST(QuerySpheres, AssetEqualsConstructorsThenBatchBitForBit) {
  const imp_asset* asset = golden().get();
  auto batch = [&](const imp_shaft* s, size_t n, float* v, uint32_t* f) {
    return imp_asset_query_batch(asset, nullptr, s, n, v, f);
  };
  auto spheres = [&](auto... args) { return imp_asset_query_spheres(asset, nullptr, args...); };
  // Few refusals, so that runs go past several chunks; then radii shared by all pairs.
  BallPairs p = random_pairs(60000, golden_size(), 5);
  for (size_t i = 0; i < p.size(); ++i) {
    if (i % 6000 != 17 && !std::isfinite(p.ra[i] + p.rb[i] + p.a[3 * i] + p.b[3 * i]))
      p.ra[i] = p.rb[i] = 0.0f;
  }
  check_against_batch(p, 1, 1, spheres, batch);
  check_against_batch(random_pairs(20000, golden_size(), 6), 0, 1, spheres, batch);
  check_against_batch(random_pairs(20000, golden_size(), 7), 1, 0, spheres, batch);
}

TEST(QuerySpheres, SceneEqualsConstructorsThenBatchBitForBit) {
  impostor::Scene scene;
  const float s = golden_size();
  for (int i = 0; i < 4; ++i) {
    scene.add(golden(), {1, 0, 0, float(i - 2) * s, 0, 0.5f, 0, 0, 0, 0, 2, float(i) * 0.5f * s});
  }
  scene.commit();
  auto batch = [&](const imp_shaft* sh, size_t n, float* v, uint32_t* f) {
    return imp_scene_query_batch(scene.get(), nullptr, sh, n, v, f);
  };
  auto spheres = [&](auto... args) {
    return imp_scene_query_spheres(scene.get(), nullptr, args...);
  };
  check_against_batch(random_pairs(30000, 2 * s, 8), 1, 1, spheres, batch);
}

TEST(QuerySpheres, RefuseBadArgumentsBeforeAnyShaft) {
  const imp_asset* asset = golden().get();
  const float a[6] = {0, 0, -5, 1, 1, 1}, b[6] = {0, 0, 5, 1, 1, 1}, r[2] = {0.1f, 0.2f};
  float v[2] = {-1, -1};
  uint32_t f[2] = {7, 7};
  size_t bad = 99;
  imp_query_config bad_config = imp_query_config_default();
  bad_config.similarity_threshold = 2.0f;
  // An invalid config comes first, even with a refused pair (the second) among the shafts.
  EXPECT_EQ(imp_asset_query_spheres(asset, &bad_config, a, r, 1, b, r, 1, 2, v, f, &bad),
            IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(bad, 2u);
  EXPECT_EQ(v[0], -1.0f);
  EXPECT_EQ(f[0], 7u);
  EXPECT_EQ(imp_asset_query_spheres(nullptr, nullptr, a, r, 1, b, r, 1, 2, v, f, &bad),
            IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(imp_asset_query_spheres(asset, nullptr, a, nullptr, 1, b, r, 1, 2, v, f, &bad),
            IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(imp_asset_query_spheres(asset, nullptr, a, r, 1, b, r, 1, 2, nullptr, f, &bad),
            IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(v[0], -1.0f);
  // Nothing to answer; flags and bad_shaft may be NULL.
  EXPECT_EQ(imp_asset_query_spheres(asset, nullptr, nullptr, nullptr, 0, nullptr, nullptr, 0, 0,
                                    nullptr, nullptr, &bad),
            IMP_OK);
  EXPECT_EQ(bad, 0u);
  EXPECT_EQ(imp_asset_query_spheres(asset, nullptr, a, r, 1, b, r, 1, 1, v, nullptr, nullptr),
            IMP_OK);
  EXPECT_GE(v[0], 0.0f);
  // The second pair's ends coincide.
  EXPECT_EQ(imp_asset_query_spheres(asset, nullptr, a, r, 1, b, r, 1, 2, v, nullptr, &bad),
            IMP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(bad, 1u);

  impostor::Scene scene;
  EXPECT_EQ(imp_scene_query_spheres(scene.get(), nullptr, a, r, 1, b, r, 1, 1, v, f, &bad),
            IMP_ERROR_SCENE_NOT_COMMITTED);
  EXPECT_EQ(bad, 1u);
  EXPECT_EQ(imp_scene_query_spheres(nullptr, nullptr, a, r, 1, b, r, 1, 1, v, f, &bad),
            IMP_ERROR_INVALID_ARGUMENT);
  scene.commit();
  EXPECT_EQ(imp_scene_query_spheres(scene.get(), nullptr, a, r, 1, b, r, 1, 1, v, f, &bad), IMP_OK);
  EXPECT_EQ(v[0], 1.0f);  // an empty scene
}

TEST(QuerySpheres, CppWrapperAnswersAndNamesTheRefusedPair) {
  const float a[9] = {0, 0, -5, 0.1f, 0, -5, 1, 1, 1}, b[9] = {0, 0, 5, 0.1f, 0, 5, 1, 1, 1};
  const float r[3] = {0.0f, 0.2f, 0.3f};
  float want[2], got[2];
  uint32_t want_flags[2], got_flags[2];
  ASSERT_EQ(imp_asset_query_spheres(golden().get(), nullptr, a, r, 1, b, r, 0, 2, want, want_flags,
                                    nullptr),
            IMP_OK);
  golden().query_spheres(a, r, 1, b, r, 0, 2, got, got_flags);
  EXPECT_EQ(bits(got[0]), bits(want[0]));
  EXPECT_EQ(bits(got[1]), bits(want[1]));
  EXPECT_EQ(got_flags[1], want_flags[1]);
  try {
    golden().query_spheres(a, r, 1, b, r, 1, 3, got, got_flags);  // the third pair: a == b
    FAIL() << "no throw";
  } catch (const impostor::Error& e) {
    EXPECT_EQ(e.code(), IMP_ERROR_INVALID_ARGUMENT);
    EXPECT_NE(std::string(e.what()).find("imp_asset_query_spheres: pair 2 builds no shaft"),
              std::string::npos)
        << e.what();
  }
  impostor::Scene scene;
  EXPECT_THROW(scene.query_spheres(a, r, 1, b, r, 1, 2, got, got_flags), impostor::Error);
  scene.add(golden(), impostor::Scene::identity());
  scene.commit();
  scene.query_spheres(a, r, 1, b, r, 1, 2, got, got_flags);
  ASSERT_EQ(imp_asset_query_spheres(golden().get(), nullptr, a, r, 1, b, r, 1, 2, want, want_flags,
                                    nullptr),
            IMP_OK);
  EXPECT_EQ(bits(got[0]), bits(want[0]));
  EXPECT_EQ(bits(got[1]), bits(want[1]));
}

}  // namespace
