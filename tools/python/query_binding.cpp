// Vectorised shaft queries: numpy end points and radii in, libimpostor shafts built and
// answered in chunks over worker threads, visibility and flags out.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <string>

#include "bindings.h"

namespace pcso::python {

namespace {

using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;

std::string shape_string(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t d = 0; d < a.ndim(); ++d) {
    if (d > 0) s += ", ";
    s += std::to_string(a.shape(d));
  }
  return s + (a.ndim() == 1 ? ",)" : ")");
}

// `value` as contiguous float32; ValueError naming `name` when numpy cannot convert it.
FloatArray float_array(const py::object& value, const char* name) {
  FloatArray a = FloatArray::ensure(value);
  if (!a) {
    PyErr_Clear();
    const std::string got = py::str(py::type::of(value).attr("__name__"));
    std::string dtype;
    if (py::isinstance<py::array>(value))
      dtype = " of dtype " + std::string(py::str(value.attr("dtype")));
    throw py::value_error(std::string(name) + ": expected numbers convertible to float32, got " +
                          got + dtype);
  }
  return a;
}

FloatArray points(const py::object& value, const char* name) {
  FloatArray a = float_array(value, name);
  if (a.ndim() != 2 || a.shape(1) != 3) {
    throw py::value_error(std::string(name) + ": expected shape (N, 3), got " + shape_string(a));
  }
  return a;
}

// Radii: a scalar, or one per shaft.
FloatArray radii(const py::object& value, const char* name, size_t count, bool* scalar) {
  FloatArray a = float_array(value, name);
  *scalar = a.ndim() == 0;
  if (!*scalar && (a.ndim() != 1 || size_t(a.shape(0)) != count)) {
    throw py::value_error(std::string(name) + ": expected a scalar or shape (" +
                          std::to_string(count) + ",), got " + shape_string(a));
  }
  return a;
}

// Why shaft i cannot be built, in the order the constructor checks; kNone when it can.
enum class ShaftProblem { kNone, kPointA, kPointB, kRadiusA, kRadiusB, kCoincide, kProportions };

bool finite3(const float* p) {
  return std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
}

// Why libimpostor refused to build the shaft of (a, ra) and (b, rb).
ShaftProblem diagnose(const float* a, float ra, const float* b, float rb) {
  if (!finite3(a)) return ShaftProblem::kPointA;
  if (!finite3(b)) return ShaftProblem::kPointB;
  if (!(ra >= 0.0f) || !std::isfinite(ra)) return ShaftProblem::kRadiusA;
  if (!(rb >= 0.0f) || !std::isfinite(rb)) return ShaftProblem::kRadiusB;
  if (a[0] == b[0] && a[1] == b[1] && a[2] == b[2]) return ShaftProblem::kCoincide;
  return ShaftProblem::kProportions;
}

std::string point_string(const float* p) {
  char buf[128];
  std::snprintf(buf, sizeof buf, "(%g, %g, %g)", double(p[0]), double(p[1]), double(p[2]));
  return buf;
}

[[noreturn]] void raise_shaft_problem(const ShaftArrays& s, size_t i, ShaftProblem problem) {
  const std::string index = "[" + std::to_string(i) + "]";
  const float* a = s.a.data() + 3 * i;
  const float* b = s.b.data() + 3 * i;
  const float ra = s.ra.data()[s.ra_scalar ? 0 : i], rb = s.rb.data()[s.rb_scalar ? 0 : i];
  switch (problem) {
    case ShaftProblem::kPointA:
      throw py::value_error("a" + index + ": coordinates must be finite, got " + point_string(a));
    case ShaftProblem::kPointB:
      throw py::value_error("b" + index + ": coordinates must be finite, got " + point_string(b));
    case ShaftProblem::kRadiusA:
      throw py::value_error((s.ra_scalar ? std::string("ra") : "ra" + index) +
                            ": radius must be finite and >= 0, got " + std::to_string(ra));
    case ShaftProblem::kRadiusB:
      throw py::value_error((s.rb_scalar ? std::string("rb") : "rb" + index) +
                            ": radius must be finite and >= 0, got " + std::to_string(rb));
    case ShaftProblem::kCoincide:
      throw py::value_error("a" + index + " and b" + index + ": the end points coincide at " +
                            point_string(a) + " (a shaft needs a != b)");
    default:
      char radii[64];
      std::snprintf(radii, sizeof radii, "%g and %g", double(ra), double(rb));
      throw py::value_error("a" + index + " and b" + index + ": the shaft from " + point_string(a) +
                            " to " + point_string(b) + " with radii " + radii +
                            " cannot be held in float (its length, or its widths against its "
                            "length, overflow or underflow)");
  }
}

// What went wrong first (the lowest shaft index) across the workers.
struct FirstFailure {
  std::mutex mutex;
  size_t index = SIZE_MAX;
  ShaftProblem problem = ShaftProblem::kNone;
  imp_result result = IMP_OK;
  void record(size_t i, ShaftProblem p, imp_result r) {
    std::lock_guard<std::mutex> lock(mutex);
    if (i < index) index = i, problem = p, result = r;
  }
};

constexpr size_t kChunk = 512;  // shafts per task of the workers

}  // namespace

imp_query_config query_config(const py::kwargs& kwargs, bool scene_fields) {
  imp_query_config c = imp_query_config_default();
  for (const auto& [key, value] : kwargs) {
    const std::string k = py::str(key);
    try {
      if (k == "similarity_threshold") {
        c.similarity_threshold = value.cast<float>();
      } else if (k == "level_selection") {
        c.level_selection = value.cast<uint32_t>();
      } else if (k == "fallback") {
        c.fallback = value.cast<uint32_t>();
      } else if (k == "fallback_plane_count") {
        c.fallback_plane_count = value.cast<uint32_t>();
      } else if (k == "wide_rule") {
        c.wide_rule = value.cast<uint32_t>();
      } else if (k == "weighting") {
        c.weighting = value.cast<uint32_t>();
      } else if (scene_fields && k == "mask") {
        c.instance_mask = value.cast<uint32_t>();
      } else if (scene_fields && k == "skip") {
        c.skip_instance = value.is_none() ? IMP_INSTANCE_NONE : value.cast<uint32_t>();
      } else if (scene_fields && k == "min_visibility") {
        c.min_visibility = value.cast<float>();
      } else {
        throw py::type_error("query() got an unexpected keyword argument '" + k + "'");
      }
    } catch (const py::cast_error&) {
      throw py::value_error(k + ": expected " +
                            (k == "similarity_threshold" || k == "min_visibility"
                                 ? "a float"
                                 : "a non-negative integer") +
                            ", got " + std::string(py::repr(value)));
    }
  }
  return c;
}

ShaftArrays shaft_arrays(const py::object& a, const py::object& ra, const py::object& b,
                         const py::object& rb) {
  ShaftArrays s;
  s.a = points(a, "a");
  s.b = points(b, "b");
  s.count = size_t(s.a.shape(0));
  if (size_t(s.b.shape(0)) != s.count) {
    throw py::value_error("b: expected shape (" + std::to_string(s.count) + ", 3) like a, got " +
                          shape_string(s.b));
  }
  s.ra = radii(ra, "ra", s.count, &s.ra_scalar);
  s.rb = radii(rb, "rb", s.count, &s.rb_scalar);
  return s;
}

py::tuple run_query(const ShaftArrays& s, const void* object, SpheresQuery query,
                    const imp_query_config& config, int threads, bool with_sigma) {
  if (threads < 0) throw py::value_error("threads: expected >= 0, got " + std::to_string(threads));
  py::array_t<float> visibility(py::ssize_t(s.count));
  py::array_t<uint32_t> flags(py::ssize_t(s.count));
  float* vis = visibility.mutable_data();
  uint32_t* fl = flags.mutable_data();
  py::array_t<float> sigma(py::ssize_t(with_sigma ? s.count : 0));
  float* sg = with_sigma ? sigma.mutable_data() : nullptr;
  const float *a = s.a.data(), *b = s.b.data(), *ra = s.ra.data(), *rb = s.rb.data();
  const size_t ra_step = s.ra_scalar ? 0 : 1, rb_step = s.rb_scalar ? 0 : 1;
  FirstFailure failure;

  auto answer_chunks = [&](size_t first_chunk, size_t end_chunk) {
    for (size_t chunk = first_chunk; chunk < end_chunk; ++chunk) {
      const size_t begin = chunk * kChunk, n = std::min(kChunk, s.count - begin);
      size_t bad = n;
      const imp_result r = query(object, &config, a + 3 * begin, ra + begin * ra_step, ra_step,
                                 b + 3 * begin, rb + begin * rb_step, rb_step, n, vis + begin,
                                 fl + begin, sg != nullptr ? sg + begin : nullptr, &bad);
      if (bad < n) {
        const size_t i = begin + bad;
        return failure.record(i, diagnose(a + 3 * i, ra[i * ra_step], b + 3 * i, rb[i * rb_step]),
                              IMP_OK);
      }
      if (r != IMP_OK) return failure.record(begin, ShaftProblem::kNone, r);
    }
  };
  const size_t chunks = (s.count + kChunk - 1) / kChunk;
  {
    py::gil_scoped_release release;
    if (threads == 1 || chunks <= 1) {
      answer_chunks(0, chunks);
    } else {
      auto spread = [&] {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, chunks),
                          [&](const auto& range) { answer_chunks(range.begin(), range.end()); });
      };
      if (threads > 0) {
        tbb::task_arena(threads).execute(spread);
      } else {
        spread();
      }
    }
  }
  if (failure.problem != ShaftProblem::kNone)
    raise_shaft_problem(s, failure.index, failure.problem);
  if (failure.result == IMP_ERROR_INVALID_ARGUMENT) {
    throw py::value_error(
        "query config: refused by libimpostor (similarity_threshold must be in [0, 1] or "
        "SIMILARITY_AUTO, fallback_plane_count in 1..8, min_visibility in [0, 1], enums "
        "known)");
  }
  if (failure.result != IMP_OK) {
    throw impostor::Error(failure.result,
                          "query: " + std::string(imp_result_string(failure.result)));
  }
  if (with_sigma) return py::make_tuple(std::move(visibility), std::move(flags), std::move(sigma));
  return py::make_tuple(std::move(visibility), std::move(flags));
}

void register_query_constants(py::module_& m) {
  m.attr("SIMILARITY_AUTO") = IMP_SIMILARITY_AUTO;
  m.attr("LEVEL_BY_FOOTPRINT") = uint32_t(IMP_LEVEL_BY_FOOTPRINT);
  m.attr("LEVEL_BY_ENVELOPE") = uint32_t(IMP_LEVEL_BY_ENVELOPE);
  m.attr("FALLBACK_NEAREST_PLANES") = uint32_t(IMP_FALLBACK_NEAREST_PLANES);
  m.attr("FALLBACK_UNOCCLUDED") = uint32_t(IMP_FALLBACK_UNOCCLUDED);
  m.attr("WIDE_AREA_LIMIT") = uint32_t(IMP_WIDE_AREA_LIMIT);
  m.attr("WIDE_CLAMP_TOP") = uint32_t(IMP_WIDE_CLAMP_TOP);
  m.attr("WEIGHT_ABOVE_THRESHOLD") = uint32_t(IMP_WEIGHT_ABOVE_THRESHOLD);
  m.attr("WEIGHT_SIMILARITY") = uint32_t(IMP_WEIGHT_SIMILARITY);
  m.attr("FLAG_CULLED") = IMP_FLAG_CULLED;
  m.attr("FLAG_NO_CANDIDATE") = IMP_FLAG_NO_CANDIDATE;
  m.attr("FLAG_WIDER_THAN_PYRAMID") = IMP_FLAG_WIDER_THAN_PYRAMID;
  m.attr("FLAG_ENDPOINT_INSIDE") = IMP_FLAG_ENDPOINT_INSIDE;
  m.attr("FLAG_SHORT_SHAFT") = IMP_FLAG_SHORT_SHAFT;
  m.attr("FLAG_UNRELIABLE_MASK") = IMP_FLAG_UNRELIABLE_MASK;
  m.attr("MASK_ALL") = IMP_MASK_ALL;
  m.attr("INSTANCE_NONE") = IMP_INSTANCE_NONE;
  m.attr("ENCODING_UNORM8") = uint32_t(IMP_ENCODING_UNORM8);
  m.attr("ENCODING_UNORM16") = uint32_t(IMP_ENCODING_UNORM16);
  m.attr("ENCODING_HALF") = uint32_t(IMP_ENCODING_HALF);
  m.attr("ENCODING_FLOAT") = uint32_t(IMP_ENCODING_FLOAT);
  m.attr("ENCODING_BC4") = uint32_t(IMP_ENCODING_BC4);
}

}  // namespace pcso::python
