// A pinhole camera's primary rays, shared by the sample renderers.
#pragma once

#include <cmath>

#include "sampling.h"
#include "vec3.h"

namespace pcso::samples {

class PinholeCamera {
 public:
  // Looks from `eye` at `target`, `up` roughly up, vertical field of view in degrees, for an
  // image of width x height pixels (square pixels).
  PinholeCamera(Vec3 eye, Vec3 target, Vec3 up, double fov_y_degrees, int width, int height)
      : eye_(eye),
        forward_(normalize(target - eye)),
        right_(normalize(cross(forward_, up))),
        up_(cross(right_, forward_)),
        tan_half_(std::tan(0.5 * fov_y_degrees * kPi / 180.0)),
        aspect_(static_cast<double>(width) / height),
        width_(width),
        height_(height) {}

  Vec3 eye() const { return eye_; }
  // The unit direction through the image point (px, py) in pixels, (0, 0) the top-left corner:
  // pixel (i, j) has its centre at (i + 0.5, j + 0.5).
  Vec3 direction(double px, double py) const {
    const double sx = (2 * px / width_ - 1) * tan_half_ * aspect_;
    const double sy = (1 - 2 * py / height_) * tan_half_;
    return normalize(forward_ + right_ * sx + up_ * sy);
  }

 private:
  Vec3 eye_, forward_, right_, up_;
  double tan_half_, aspect_;
  int width_, height_;
};

}  // namespace pcso::samples
