#include "pyramid.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace pcso {
namespace {

// One axis of the separable blur: for every output texel k, the level-0 texels j it reads
// and their normalised weights. Output texel centres sit at x_k = -R + (k + 0.5) * stride in
// level-0 texel units (the level is padded by R on both sides); input centres at j + 0.5.
struct AxisTaps {
  std::vector<int64_t> first;   // first input index of each output texel
  std::vector<uint32_t> count;  // taps per output texel
  std::vector<size_t> offset;   // start of its weights in `weights`
  std::vector<double> weights;
};

AxisTaps make_axis_taps(uint32_t in_size, uint32_t out_size, double radius, uint32_t stride,
                        double sigma) {
  AxisTaps taps;
  taps.first.resize(out_size);
  taps.count.resize(out_size);
  taps.offset.resize(out_size);
  const double inv2s2 = 1.0 / (2.0 * sigma * sigma);
  for (uint32_t k = 0; k < out_size; ++k) {
    const double x = -radius + (k + 0.5) * stride;
    // Inputs j with |x - (j + 0.5)| <= radius, on the infinite lattice (zeros outside).
    const int64_t j0 = static_cast<int64_t>(std::ceil(x - 0.5 - radius - 1e-9));
    const int64_t j1 = static_cast<int64_t>(std::floor(x - 0.5 + radius + 1e-9));
    double sum = 0;
    const size_t start = taps.weights.size();
    for (int64_t j = j0; j <= j1; ++j) {
      const double d = x - (static_cast<double>(j) + 0.5);
      const double w = std::exp(-d * d * inv2s2);
      sum += w;
      taps.weights.push_back(w);
    }
    // Keep only the taps inside the input; normalise over all of them (outside is zero).
    int64_t lo = std::max<int64_t>(j0, 0), hi = std::min<int64_t>(j1, int64_t(in_size) - 1);
    taps.first[k] = lo;
    taps.count[k] = hi >= lo ? static_cast<uint32_t>(hi - lo + 1) : 0;
    taps.offset[k] = start + static_cast<size_t>(lo - j0);
    for (size_t w = start; w < taps.weights.size(); ++w) taps.weights[w] /= sum;
  }
  return taps;
}

}  // namespace

PyramidLevel blur_level(const CoverageImage& level0, uint32_t level, double sigma_scale) {
  if (level == 0) throw std::invalid_argument("blur_level: level 0 is the silhouette itself");
  const double radius = level_radius_texels(level);
  const uint32_t stride = level_stride(level);
  const double sigma = sigma_scale * radius;
  const uint32_t pad = static_cast<uint32_t>(radius);

  PyramidLevel out;
  CoverageImage& img = out.image;
  img.width = (level0.width + 2 * pad + stride - 1) / stride;
  img.height = (level0.height + 2 * pad + stride - 1) / stride;
  img.texel_size = level0.texel_size * stride;
  img.origin_u = level0.origin_u - radius * level0.texel_size;
  img.origin_v = level0.origin_v - radius * level0.texel_size;
  img.texels.assign(size_t(img.width) * img.height, 0.0f);
  out.blur_radius = radius * level0.texel_size;
  out.sigma = sigma * level0.texel_size;

  const AxisTaps tu = make_axis_taps(level0.width, img.width, radius, stride, sigma);
  const AxisTaps tv = make_axis_taps(level0.height, img.height, radius, stride, sigma);

  // Horizontal pass over every level-0 row, then vertical pass; double accumulators keep the
  // result independent of summation order across threads (there is none inside a level).
  std::vector<double> tmp(size_t(level0.height) * img.width, 0.0);
  for (uint32_t j = 0; j < level0.height; ++j) {
    const float* row = level0.texels.data() + size_t(j) * level0.width;
    double* dst = tmp.data() + size_t(j) * img.width;
    for (uint32_t k = 0; k < img.width; ++k) {
      const double* w = tu.weights.data() + tu.offset[k];
      const float* src = row + tu.first[k];
      double s = 0;
      for (uint32_t t = 0; t < tu.count[k]; ++t) s += w[t] * src[t];
      dst[k] = s;
    }
  }
  std::vector<double> acc(img.width);
  for (uint32_t m = 0; m < img.height; ++m) {
    const double* w = tv.weights.data() + tv.offset[m];
    std::fill(acc.begin(), acc.end(), 0.0);
    for (uint32_t t = 0; t < tv.count[m]; ++t) {
      const double* src = tmp.data() + size_t(tv.first[m] + t) * img.width;
      for (uint32_t k = 0; k < img.width; ++k) acc[k] += w[t] * src[k];
    }
    float* dst = img.texels.data() + size_t(m) * img.width;
    for (uint32_t k = 0; k < img.width; ++k) dst[k] = static_cast<float>(acc[k]);
  }
  return out;
}

CoverageImage depth_level(const CoverageImage& moment0, const CoverageImage& coverage,
                          uint32_t level, double sigma_scale) {
  CoverageImage depth = level == 0 ? moment0 : blur_level(moment0, level, sigma_scale).image;
  if (depth.width != coverage.width || depth.height != coverage.height) {
    throw std::invalid_argument("depth_level: coverage is not of this level's grid");
  }
  // Below this coverage a texel's moment is rounding noise, not an occluder.
  constexpr float kMinCoverage = 1e-6f;
  for (size_t i = 0; i < depth.texels.size(); ++i) {
    const float c = coverage.texels[i];
    depth.texels[i] = c > kMinCoverage ? depth.texels[i] / c : 0.0f;
  }
  return depth;
}

}  // namespace pcso
