// What the pieces of the `pcso` Python module share: errors, the shared owner of an open asset,
// and the vectorised query runner. Each register_* function adds one part of the API to the
// module (module.cpp calls them in order).
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstddef>
#include <cstdint>
#include <exception>
#include <memory>
#include <string>

#include "impostor/impostor.hpp"

namespace pcso::python {

namespace py = pybind11;

// ---- errors (errors.cpp) ---------------------------------------------------------------------

// Raised in Python as pcso.Error with .code = `code`: an imp_result name ("IMP_ERROR_TRUNCATED")
// for libimpostor's failures, or INPUT_ERROR (a mesh the baker refuses), EXR_ERROR (an EXR
// the importer refuses or cannot write) and IO_ERROR (a file that cannot be read or written).
// impostor::Error (impostor.hpp) is raised the same way, with its result's name.
class ModuleError : public std::exception {
 public:
  ModuleError(std::string code, std::string message)
      : code_(std::move(code)), message_(std::move(message)) {}
  const char* what() const noexcept override { return message_.c_str(); }
  const std::string& code() const { return code_; }

 private:
  std::string code_, message_;
};

// "IMP_ERROR_TRUNCATED" for IMP_ERROR_TRUNCATED: the name part of imp_result_string().
std::string result_name(imp_result result);

// Creates pcso.Error and the translators of ModuleError and impostor::Error into it.
void register_errors(py::module_& m);

// Runs `body` and turns the baker's and the EXR tools' exceptions into ModuleError (and
// std::invalid_argument, bad settings, into ValueError): the one place where the tools'
// error classes meet Python.
[[noreturn]] void rethrow_tool_error(std::exception_ptr error);
template <class Body>
auto translate_tool_errors(Body body) -> decltype(body()) {
  try {
    return body();
  } catch (...) {
    rethrow_tool_error(std::current_exception());
  }
}

// ---- assets (asset_binding.cpp) --------------------------------------------------------------

// An open asset, shared by the Python Asset, the level arrays that view its mapping and the
// scenes that instance it: the mapping lives until the last of them is gone.
using SharedAsset = std::shared_ptr<const impostor::Asset>;

// The Python-side pcso.Asset: a SharedAsset until close().
class AssetObject {
 public:
  AssetObject(SharedAsset asset, std::string path)
      : asset_(std::move(asset)), path_(std::move(path)) {}
  // The open asset; pcso.Error (IMP_ERROR_INVALID_ARGUMENT) once closed.
  const SharedAsset& shared() const;
  const impostor::Asset& get() const { return *shared(); }
  const std::string& path() const { return path_; }
  bool closed() const { return asset_ == nullptr; }
  void close() { asset_.reset(); }

 private:
  SharedAsset asset_;
  std::string path_;
};

void register_asset(py::module_& m);

// ---- queries (query_binding.cpp) -------------------------------------------------------------

// imp_query_config_default() with the fields named in `kwargs` (similarity_threshold,
// level_selection, fallback, fallback_plane_count, wide_rule, weighting; with `scene_fields`
// also mask (instance_mask), skip (skip_instance, None for none) and min_visibility).
// TypeError for any other keyword, ValueError for a value of the wrong type.
imp_query_config query_config(const py::kwargs& kwargs, bool scene_fields);

// The shafts of a vectorised query: a, b of shape (N, 3), ra, rb of shape (N,) or scalars, as
// contiguous float32 (converted from any numeric dtype; ValueError naming the argument
// otherwise).
struct ShaftArrays {
  py::array_t<float, py::array::c_style | py::array::forcecast> a, b, ra, rb;
  size_t count = 0;
  bool ra_scalar = false, rb_scalar = false;
};
ShaftArrays shaft_arrays(const py::object& a, const py::object& ra, const py::object& b,
                         const py::object& rb);

// imp_asset_query_spheres_sigma or imp_scene_query_spheres_sigma bound to its object (sigma
// may be null: the plain ball-pair query).
using SpheresQuery = imp_result (*)(const void* object, const imp_query_config* config,
                                    const float* a, const float* ra, size_t ra_stride,
                                    const float* b, const float* rb, size_t rb_stride, size_t count,
                                    float* visibility, uint32_t* flags, float* sigma,
                                    size_t* bad_shaft);

// Answers the shaft of (a[i], ra[i]) and (b[i], rb[i]) for every i with `query`, which builds
// them with libimpostor's constructor and answers them with its batch call, in chunks spread
// over `threads` workers (0: hardware threads), without the GIL. Returns (visibility float32
// (N,), flags uint32 (N,)), and with `with_sigma` a third array, the predicted error sigma
// float32 (N,). Every answer is computed alone, so the thread count never changes
// a value. ValueError for a config the library refuses, then for the first pair it cannot
// build (a non-finite coordinate, a negative or non-finite radius, coinciding points,
// proportions a float shaft cannot hold); pcso.Error for any other failure.
py::tuple run_query(const ShaftArrays& shafts, const void* object, SpheresQuery query,
                    const imp_query_config& config, int threads, bool with_sigma);

// Binds `query(a, ra, b, rb, *, threads=0, sigma=False, **config)` on `cls`: the arrays become
// ShaftArrays and the keywords an imp_query_config (`scene_fields` as query_config), then
// answer(self, shafts, config, threads, sigma) returns run_query's tuple.
template <class Class, class Answer>
void def_query(Class& cls, bool scene_fields, const char* doc, Answer answer) {
  cls.def(
      "query",
      [scene_fields, answer](const typename Class::type& self, const py::object& a,
                             const py::object& ra, const py::object& b, const py::object& rb,
                             int threads, bool sigma, const py::kwargs& config) {
        return answer(self, shaft_arrays(a, ra, b, rb), query_config(config, scene_fields), threads,
                      sigma);
      },
      py::arg("a"), py::arg("ra"), py::arg("b"), py::arg("rb"), py::kw_only(),
      py::arg("threads") = 0, py::arg("sigma") = false, doc);
}

void register_query_constants(py::module_& m);

// ---- scenes and tools ------------------------------------------------------------------------

void register_scene(py::module_& m);  // scene_binding.cpp
void register_tools(py::module_& m);  // tools_binding.cpp: bake, EXR, verify, checksum64

}  // namespace pcso::python
