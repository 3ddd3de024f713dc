// pcso.Scene: instances of assets under affine transforms, queried like an asset.
#include <array>
#include <cstring>
#include <mutex>
#include <shared_mutex>
#include <string>
#include <vector>

#include "bindings.h"

namespace pcso::python {

namespace {

// The Python-side pcso.Scene. It keeps every instanced asset open, and a lock keeps
// changes (add, set_mask, commit) from racing with queries that run without the GIL.
class SceneObject {
 public:
  uint32_t add(const AssetObject& asset, const py::object& matrix);
  py::tuple query(const ShaftArrays& shafts, const imp_query_config& config, int threads,
                  bool sigma) const;
  void set_mask(uint32_t id, uint32_t mask) {
    std::unique_lock<std::shared_mutex> lock(mutex_);
    scene_.set_mask(id, mask);
  }
  void commit() {
    py::gil_scoped_release release;  // a BVH over many instances takes a while
    std::unique_lock<std::shared_mutex> lock(mutex_);
    scene_.commit();
  }
  uint32_t size() const { return scene_.size(); }

 private:
  std::vector<SharedAsset> assets_;  // declared before scene_: destroyed after it
  impostor::Scene scene_;
  mutable std::shared_mutex mutex_;
};

// A 3x4 or 4x4 object-to-world matrix as the 12 row-major floats of imp_scene_add_instance.
std::array<float, 12> affine_rows(const py::object& matrix) {
  using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
  DoubleArray m = DoubleArray::ensure(matrix);
  if (!m) {
    PyErr_Clear();
    throw py::value_error("matrix: expected a 3x4 or 4x4 array of numbers");
  }
  if (m.ndim() != 2 || m.shape(1) != 4 || (m.shape(0) != 3 && m.shape(0) != 4)) {
    std::string shape;
    for (py::ssize_t d = 0; d < m.ndim(); ++d)
      shape += (d ? ", " : "") + std::to_string(m.shape(d));
    throw py::value_error("matrix: expected shape (3, 4) or (4, 4), got (" + shape + ")");
  }
  if (m.shape(0) == 4 &&
      !(m.at(3, 0) == 0 && m.at(3, 1) == 0 && m.at(3, 2) == 0 && m.at(3, 3) == 1)) {
    throw py::value_error("matrix: the last row of a 4x4 matrix must be 0 0 0 1 (affine), got " +
                          std::to_string(m.at(3, 0)) + " " + std::to_string(m.at(3, 1)) + " " +
                          std::to_string(m.at(3, 2)) + " " + std::to_string(m.at(3, 3)));
  }
  std::array<float, 12> rows;
  for (size_t i = 0; i < 12; ++i) rows[i] = float(m.data()[i]);
  return rows;
}

uint32_t SceneObject::add(const AssetObject& asset, const py::object& matrix) {
  const std::array<float, 12> rows = affine_rows(matrix);
  const SharedAsset& shared = asset.shared();
  std::unique_lock<std::shared_mutex> lock(mutex_);
  uint32_t id = 0;
  const imp_result r = imp_scene_add_instance(scene_.get(), shared->get(), rows.data(), &id);
  if (r == IMP_ERROR_INVALID_ARGUMENT) {
    throw py::value_error("matrix: must be finite and invertible, got " +
                          std::string(py::str(matrix)));
  }
  if (r != IMP_OK) throw impostor::Error(r, "imp_scene_add_instance: " + result_name(r));
  assets_.push_back(shared);
  return id;
}

imp_result scene_spheres(const void* scene, const imp_query_config* config, const float* a,
                         const float* ra, size_t ra_stride, const float* b, const float* rb,
                         size_t rb_stride, size_t count, float* visibility, uint32_t* flags,
                         float* sigma, size_t* bad_shaft) {
  return imp_scene_query_spheres_sigma(static_cast<const imp_scene*>(scene), config, a, ra,
                                       ra_stride, b, rb, rb_stride, count, visibility, flags, sigma,
                                       bad_shaft);
}

py::tuple SceneObject::query(const ShaftArrays& shafts, const imp_query_config& config, int threads,
                             bool sigma) const {
  std::shared_lock<std::shared_mutex> lock(mutex_);
  return run_query(shafts, scene_.get(), &scene_spheres, config, threads, sigma);
}

}  // namespace

void register_scene(py::module_& m) {
  py::class_<SceneObject> scene(
      m, "Scene",
      "Instances of assets in world space (libimpostor's imp_scene). A "
      "shaft's visibility through the scene is the product of the "
      "visibilities of the instances it meets. The scene keeps its assets "
      "open.");
  scene.def(py::init<>(), "An empty scene")
      .def("add", &SceneObject::add, py::arg("asset"), py::arg("matrix"),
           "Adds an instance of asset under the object-to-world matrix, a 3x4 or 4x4 array "
           "(row-major: world = M[:3, :3] @ p + M[:3, 3]; a 4x4 must end in 0 0 0 1). Returns "
           "the instance id: 0, 1, ... in order of addition. The scene must be committed "
           "again before the next query.")
      .def("set_mask", &SceneObject::set_mask, py::arg("id"), py::arg("mask"),
           "Sets the 32-bit mask of instance id (MASK_ALL when added): queries with mask=m "
           "visit it only when (mask & m) != 0. pcso.Error (IMP_ERROR_OUT_OF_RANGE) for an "
           "unknown id. The scene must be committed again before the next query.")
      .def("commit", &SceneObject::commit,
           "Builds the scene's acceleration structure (a BVH over the instances' world "
           "boxes). Required before queries and after any add() or set_mask(); queries on a "
           "scene changed since its last commit raise pcso.Error "
           "(IMP_ERROR_SCENE_NOT_COMMITTED).")
      .def("__len__", &SceneObject::size, "The number of instances")
      .def("__repr__", [](const SceneObject& s) {
        return "<pcso.Scene with " + std::to_string(s.size()) + " instances>";
      });
  def_query(scene, true,
            "Visibility of N world-space shafts through the committed scene: as Asset.query; "
            "flags are OR-ed over the instances a shaft meets. Scene keywords: mask (visit only "
            "instances whose mask shares a bit with it), skip (an instance id to ignore, e.g. "
            "the one a shading point lies on), min_visibility (opacity cut in [0, 1]: answers "
            "below it may be partial products).",
            [](const SceneObject& s, const ShaftArrays& shafts, const imp_query_config& config,
               int threads, bool sigma) { return s.query(shafts, config, threads, sigma); });
}

}  // namespace pcso::python
