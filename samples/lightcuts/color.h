// Linear RGB in double precision, for radiance, irradiance and light intensities.
#pragma once

namespace pcso::lightcuts {

struct Rgb {
  double r = 0, g = 0, b = 0;

  // Rec. 709 luminance: the scalar in which the cut's error is measured.
  double luminance() const { return 0.2126 * r + 0.7152 * g + 0.0722 * b; }
  double max() const { return r > g ? (r > b ? r : b) : (g > b ? g : b); }
};

inline Rgb operator+(Rgb a, Rgb b) {
  return {a.r + b.r, a.g + b.g, a.b + b.b};
}
inline Rgb operator-(Rgb a, Rgb b) {
  return {a.r - b.r, a.g - b.g, a.b - b.b};
}
inline Rgb operator*(Rgb a, Rgb b) {
  return {a.r * b.r, a.g * b.g, a.b * b.b};
}
inline Rgb operator*(Rgb a, double s) {
  return {a.r * s, a.g * s, a.b * s};
}
inline Rgb operator*(double s, Rgb a) {
  return a * s;
}
inline Rgb& operator+=(Rgb& a, Rgb b) {
  return a = a + b;
}
inline Rgb& operator-=(Rgb& a, Rgb b) {
  return a = a - b;
}

}  // namespace pcso::lightcuts
