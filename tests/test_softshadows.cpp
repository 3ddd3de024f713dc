// The soft-shadow sample's renderer (samples/softshadows) on a case whose answer is
// known: a square occluder parallel to the ground, above it, under a spherical light.
//
// Exact visibility. From a ground point p (y = 0) the light of radius R at distance D fills
// the cone of half-angle alpha (sin alpha = R / D) around w = (c - p) / D, of solid angle
// Omega = 2 pi (1 - cos alpha); visibility is the unblocked fraction of that solid angle.
// A point x of the square (plane y = h) is seen from p along q = x - p = (X, h, Z), with
// X = x - p.x, Z = z - p.z, and a patch dA of it subtends d omega = h / |q|^3 dA. So
//   V(p) = 1 - (1 / Omega) * integral over the square of [q in the cone] h / |q|^3 dA.
// For a fixed Z the cone condition dot(q, w) >= cos(alpha) |q| is the quadratic inequality
//   A X^2 + B X + C >= 0,  A = w_x^2 - cos^2(alpha),  B = 2 w_x k,
//   C = k^2 - cos^2(alpha) (h^2 + Z^2),  k = w_y h + w_z Z,
// (squaring admits the opposite nappe too, but it points below the ground and never reaches
// the plane y = h > 0). When every direction of the cone climbs (the light is high enough)
// A < 0 and the solutions form one interval [X1, X2]: the chord of the ellipse in which the
// cone meets the plane. Clipped to the square's extent it is integrated analytically,
//   integral dX h / (X^2 + s^2)^(3/2) = h X / (s^2 sqrt(X^2 + s^2)),  s^2 = h^2 + Z^2,
// and the remaining integral over Z is a dense midpoint sum (the integrand is continuous;
// its square-root ends at the ellipse's tangents make the rule's error fall as rows^-1.5,
// below 1e-5 at the rows used here).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "bake.h"
#include "impostor/impostor.hpp"
#include "render.h"

namespace {

using pcso::Vec3;
using namespace pcso::softshadows;

// The occluder: the square |x|, |z| <= half in the plane y = height. The case of the tests:
// a square of side 1 at height 1.5 under a light of radius 1 about 6 above the ground (off
// centre, so that no symmetry hides an error): a penumbra about 0.67 wide, as wide as the
// square, the soft regime of the paper's Figure 7.
struct Square {
  double half = 0.5;
  double height = 1.5;
};

SphereLight test_light() {
  SphereLight l;
  l.center = {0.6, 6.0, 0.3};
  l.radius = 1.0;
  return l;
}

// Exact visibility of `light` from the ground point p past the square (see the top).
double exact_visibility(Vec3 p, const SphereLight& light, const Square& sq = {}, int rows = 6000) {
  const Vec3 to = light.center - p;
  const double d = length(to);
  const Vec3 w = to * (1.0 / d);
  const double sin2 = (light.radius / d) * (light.radius / d), cos2 = 1.0 - sin2;
  const double h = sq.height - p.y;
  const double a = w.x * w.x - cos2;
  EXPECT_LT(a, 0.0) << "the light is too low: the cone does not meet y = h in an ellipse";
  const double z_lo = -sq.half - p.z, z_hi = sq.half - p.z, dz = (z_hi - z_lo) / rows;
  const double x_lo = -sq.half - p.x, x_hi = sq.half - p.x;
  double blocked = 0;
  for (int r = 0; r < rows; ++r) {
    const double z = z_lo + (r + 0.5) * dz;
    const double s2 = h * h + z * z;
    const double k = w.y * h + w.z * z;
    const double b = 2 * w.x * k, c = k * k - cos2 * s2;
    const double disc = b * b - 4 * a * c;
    if (disc <= 0) continue;
    const double root = std::sqrt(disc);
    const double x1 = std::max(x_lo, (-b + root) / (2 * a));
    const double x2 = std::min(x_hi, (-b - root) / (2 * a));
    if (!(x2 > x1)) continue;
    auto antiderivative = [&](double x) { return h * x / (s2 * std::sqrt(x * x + s2)); };
    blocked += (antiderivative(x2) - antiderivative(x1)) * dz;
  }
  const double omega = 2 * kPi * sin2 / (1 + std::sqrt(cos2));  // 2 pi (1 - cos alpha)
  return 1.0 - blocked / omega;
}

pcso::LoadedMesh square_mesh(const Square& sq) {
  const double a = sq.half, y = sq.height;
  pcso::LoadedMesh m;
  m.mesh.positions = {{-a, y, -a}, {a, y, -a}, {a, y, a}, {-a, y, a}};
  m.mesh.triangles = {{0, 2, 1}, {0, 3, 2}};  // facing +y
  m.stats.triangles_read = 2;
  m.source_name = "square";
  return m;
}

// The square baked in memory (`planes` planes, the baker's other defaults) and its scene.
struct SquareScene {
  explicit SquareScene(uint32_t planes = pcso::BakeSettings{}.planes)
      : mesh(square_mesh(Square{})),
        bytes(pcso::bake_impostor(mesh, settings(planes))),
        asset(impostor::Asset::open_memory(bytes.data(), bytes.size())),
        scene(mesh.mesh, Placement{}, asset, test_light(), 6.0) {}
  static pcso::BakeSettings settings(uint32_t planes) {
    pcso::BakeSettings s;
    s.planes = planes;
    return s;
  }
  pcso::LoadedMesh mesh;
  std::vector<uint8_t> bytes;
  impostor::Asset asset;
  ShadowScene scene;
};

// Ground points on an n x n grid over [-1.6, 1.6]^2, around the shadow (a top view of the
// ground with the occluder left out): the "render" whose every pixel has a closed form.
ShadingPoints ground_grid(int n) {
  ShadingPoints points;
  points.width = n;
  points.height = n;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const double x = -1.6 + 3.2 * (i + 0.5) / n, z = -1.6 + 3.2 * (j + 0.5) / n;
      points.add(Surface::ground, {x, 0, z}, {0, 1, 0}, test_light());
    }
  }
  return points;
}

std::vector<float> exact_image(const ShadingPoints& points) {
  std::vector<float> v(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    v[i] = static_cast<float>(exact_visibility(points.position[i], test_light()));
  }
  return v;
}

ShadowMethod method(const char* text) {
  return ShadowMethod::parse(text, Fallback::none);
}

TEST(SoftShadowsClosedForm, KnownValues) {
  const double a = Square{}.half;
  SphereLight above = test_light();
  // Under the middle of an edge with the light straight above: the edge's vertical plane
  // halves the cone (whose footprint on the square, radius 0.26, stays inside the edge).
  above.center = {a, 6.0, 0.0};
  EXPECT_NEAR(exact_visibility({a, 0, 0}, above), 0.5, 2e-5);
  // Under a corner with the light above it: a quarter of the cone is blocked.
  above.center = {a, 6.0, a};
  EXPECT_NEAR(exact_visibility({a, 0, a}, above), 0.75, 2e-5);
  // Deep in the umbra (the rule's error: 1 - V where the whole cone is blocked) and far
  // outside the shadow.
  EXPECT_NEAR(exact_visibility({-0.2, 0, -0.1}, test_light()), 0.0, 2e-5);
  EXPECT_NEAR(exact_visibility({1.5, 0, 1.5}, test_light()), 1.0, 1e-12);
}

TEST(SoftShadowsClosedForm, DistributedRayTracingConverges) {
  SquareScene s;
  const ShadingPoints points = ground_grid(48);
  const std::vector<float> exact = exact_image(points);
  ShadowOptions options;
  options.threads = 2;
  double previous = 1.0;
  for (const char* m : {"rays:16", "rays:256", "rays:4096"}) {
    const ShadowImage img = compute_shadows(s.scene, points, method(m), options);
    const ErrorStats e = compare_visibility(points, img.visibility, exact);
    RecordProperty(std::string(m) + "_rmse_penumbra", std::to_string(e.rmse_penumbra));
    std::printf("%-10s penumbra RMSE %.5f (bias %+.5f) over %llu pixels, image %.5f\n", m,
                e.rmse_penumbra, e.bias_penumbra,
                static_cast<unsigned long long>(e.penumbra_pixels), e.rmse_image);
    EXPECT_GT(e.penumbra_pixels, 500u);
    EXPECT_LT(e.rmse_penumbra, 0.5 * previous) << m;
    previous = e.rmse_penumbra;
    // Independent stratified samples: no bias beyond noise.
    EXPECT_LT(std::fabs(e.bias_penumbra), 0.2 * e.rmse_penumbra + 2e-4) << m;
  }
  // Measured 0.0008 (stratified: the error falls about as N^-0.75).
  EXPECT_LT(previous, 0.003) << "4096 rays should match the closed form closely";
}

// The impostor's error against the closed form, over the penumbra (exact visibility strictly
// between 0.02 and 0.98) and over the whole grid.
//
// Measured (48 x 48 grid, 64 texels, unorm8):
//   16 planes, threshold 0.85 (the paper's):  shaft 0.125 penumbra, bias +0.10; image 0.071;
//                                              shafts:4 0.121
//   144 planes, automatic threshold (the defaults, 0.983): shaft 0.024 penumbra, bias
//                                              +0.009; image 0.015; shafts:4 0.035
//   (144 planes at a fixed 0.97: shaft 0.025, shafts:4 0.036)
// (for scale: 16 stratified rays give 0.049, 64 rays 0.019). Most of the 16-plane error is
// angular: a candidate plane tilted by theta from the (nearly vertical) shaft sees the flat
// square through the plane through its centre, and for a shaft crossing at distance z0 from
// the centre along the tilt that reads the square's coverage at z0 (1 + tan^2 theta): the
// square looks cos^2 theta times smaller (down to 0.72 at the 32 degrees a 0.85 threshold
// admits), so visibility is biased high. Denser planes with a stricter threshold shrink
// theta. Each bound is the larger of the two methods' measurements plus 25-30% (room for bake
// and query changes that keep the picture; one that moves the error by more is worth a look);
// the dense penumbra bound is about the error of 16 stratified rays.
struct ShaftCase {
  uint32_t planes;
  float threshold;
  double penumbra_bound, image_bound;
};
// Readable parameters in failure messages.
void PrintTo(const ShaftCase& c, std::ostream* os) {
  *os << c.planes << " planes, threshold "
      << (c.threshold == IMP_SIMILARITY_AUTO ? std::string("auto") : std::to_string(c.threshold));
}

class SoftShadowsShaft : public ::testing::TestWithParam<ShaftCase> {};

TEST_P(SoftShadowsShaft, WithinBoundOfClosedForm) {
  const ShaftCase c = GetParam();
  SquareScene s(c.planes);
  const ShadingPoints points = ground_grid(48);
  const std::vector<float> exact = exact_image(points);
  ShadowOptions options;
  options.threads = 2;
  options.query.similarity_threshold = c.threshold;
  for (const char* m : {"shaft", "shafts:4"}) {
    const ShadowImage img = compute_shadows(s.scene, points, method(m), options);
    const ErrorStats e = compare_visibility(points, img.visibility, exact);
    RecordProperty(std::string(m) + "_rmse_penumbra", std::to_string(e.rmse_penumbra));
    std::printf("%u planes, threshold %.4f, %-9s penumbra RMSE %.4f (bias %+.4f), image %.4f\n",
                c.planes, static_cast<double>(s.asset.similarity_threshold(&options.query)), m,
                e.rmse_penumbra, e.bias_penumbra, e.rmse_image);
    // Ground points well below a flat occluder: the method's own domain, nothing flagged.
    const size_t g = static_cast<size_t>(Surface::ground);
    EXPECT_EQ(img.unreliable[g], 0u) << m;
    EXPECT_EQ(img.lit[g], points.size()) << m;
    EXPECT_LT(e.rmse_penumbra, c.penumbra_bound) << m;
    EXPECT_LT(e.rmse_image, c.image_bound) << m;
  }
}

INSTANTIATE_TEST_SUITE_P(Configurations, SoftShadowsShaft,
                         ::testing::Values(ShaftCase{16, 0.85f, 0.16, 0.09},
                                           ShaftCase{144, IMP_SIMILARITY_AUTO, 0.045, 0.025}),
                         [](const ::testing::TestParamInfo<ShaftCase>& param_info) {
                           return std::to_string(param_info.param.planes) + "planes";
                         });

TEST(SoftShadowsRender, CameraFallbackAndThreads) {
  SquareScene s;
  Camera camera;
  camera.eye = {0.4, 3.5, 3.0};
  camera.target = {0.0, 0.7, 0.0};
  camera.fov_y_degrees = 45;
  const ShadingPoints points = trace_camera(s.scene, camera, 64, 48, 2);
  const size_t g = static_cast<size_t>(Surface::ground), m = static_cast<size_t>(Surface::mesh);
  size_t counts[3] = {0, 0, 0};
  for (Surface surface : points.surface) ++counts[static_cast<size_t>(surface)];
  std::printf("camera: %zu ground, %zu mesh, %zu background pixels\n", counts[g], counts[m],
              counts[0]);
  EXPECT_GT(counts[m], 100u);  // the square's top
  EXPECT_GT(counts[g], 1000u);

  ShadowOptions options;
  options.threads = 1;
  options.fallback_rays = 16;
  const ShadowImage with = compute_shadows(s.scene, points, method("shaft@rays"), options);
  const ShadowImage without = compute_shadows(s.scene, points, method("shaft@none"), options);
  // Points on the mesh are the occluder's own surface: always unreliable for its impostor
  // and, with the fallback, traced with rays; without it, none is.
  EXPECT_GT(with.lit[m], 100u);
  EXPECT_EQ(with.unreliable[m], with.lit[m]);
  EXPECT_EQ(with.fallen_back[m], with.lit[m]);
  EXPECT_EQ(with.fallen_back[g], with.unreliable[g]);
  EXPECT_EQ(without.fallen_back[m] + without.fallen_back[g], 0u);
  for (size_t i = 0; i < points.size(); ++i) {
    if (points.surface[i] == Surface::mesh && points.direct[i] > 0) {
      EXPECT_EQ(with.visibility[i], 1.0f) << "nothing lies between the square's top and the light";
    }
    EXPECT_GE(without.visibility[i], 0.0f);
    EXPECT_LE(without.visibility[i], 1.0f);
  }
  // Per-pixel sample streams: the image does not depend on the thread count.
  options.threads = 3;
  EXPECT_EQ(compute_shadows(s.scene, points, method("shaft@rays"), options).visibility,
            with.visibility);
  const ShadowImage rays3 = compute_shadows(s.scene, points, method("rays:8"), options);
  options.threads = 1;
  EXPECT_EQ(compute_shadows(s.scene, points, method("rays:8"), options).visibility,
            rays3.visibility);
}

TEST(SoftShadowsRender, MethodNames) {
  EXPECT_EQ(ShadowMethod::parse("rays:64", Fallback::rays).name(), "rays-64");
  EXPECT_EQ(ShadowMethod::parse("shaft", Fallback::none).name(), "shaft");
  EXPECT_EQ(ShadowMethod::parse("shaft", Fallback::rays).name(), "shaft-fallback");
  EXPECT_EQ(ShadowMethod::parse("shafts:4@none", Fallback::rays).name(), "shafts-4");
  EXPECT_EQ(ShadowMethod::parse("shafts:9@rays", Fallback::none).name(), "shafts-9-fallback");
  for (const char* bad :
       {"ray:4", "rays:", "rays:0", "rays:4@none", "shafts:x", "shaft@maybe", "shafts:-1", ""}) {
    EXPECT_THROW(ShadowMethod::parse(bad, Fallback::none), std::invalid_argument) << bad;
  }
}

}  // namespace
