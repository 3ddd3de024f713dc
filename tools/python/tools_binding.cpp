// The tools from Python: baking (from a mesh file or from numpy arrays), the EXR view, file
// verification and the format's checksum.
#include <pybind11/stl.h>

#include <chrono>
#include <string>

#include "asset_verify.h"
#include "bake.h"
#include "bindings.h"
#include "depth_choice.h"
#include "exr_layers.h"
#include "mesh_validation.h"
#include "texel_encoding.h"

namespace pcso::python {

namespace {

// BakeSettings and the depth mode from the keyword arguments of bake() and bake_mesh(); TypeError
// for an unknown keyword, ValueError for an unknown encoding or depth. The values themselves are
// checked by the baker.
BakeSettings bake_settings(const py::kwargs& kwargs, eval::DepthMode* depth) {
  BakeSettings s;
  *depth = eval::DepthMode::automatic;
  for (const auto& [key, value] : kwargs) {
    const std::string k = py::str(key);
    if (k == "planes") {
      s.planes = value.cast<uint32_t>();
    } else if (k == "resolution") {
      s.resolution = value.cast<uint32_t>();
    } else if (k == "levels") {
      s.levels = value.cast<uint32_t>();
    } else if (k == "encoding") {
      const std::string name = value.cast<std::string>();
      s.encoding = encoding_from_name(name);
      if (s.encoding == 0) {
        throw py::value_error("encoding: unknown '" + name +
                              "' (unorm8, unorm16, half, float, bc4)");
      }
    } else if (k == "supersample") {
      s.supersample = value.cast<uint32_t>();
    } else if (k == "sigma_scale") {
      s.sigma_scale = value.cast<float>();
    } else if (k == "threads") {
      s.threads = value.cast<int>();
    } else if (k == "depth") {  // True (on), False (off) or "auto" (the default)
      if (py::isinstance<py::bool_>(value)) {
        *depth = value.cast<bool>() ? eval::DepthMode::on : eval::DepthMode::off;
      } else if (py::isinstance<py::str>(value) && value.cast<std::string>() == "auto") {
        *depth = eval::DepthMode::automatic;
      } else {
        throw py::value_error("depth: expected True, False or 'auto', got " +
                              std::string(py::repr(value)));
      }
    } else if (k == "max_triangles") {
      s.load_limits.max_triangles = value.cast<uint64_t>();
    } else if (k == "max_mesh_bytes") {
      s.load_limits.max_file_bytes = value.cast<uint64_t>();
    } else {
      throw py::type_error("bake() got an unexpected keyword argument '" + k + "'");
    }
  }
  return s;
}

// The keys of `pcso bake --json`.
py::dict report_dict(const BakeReport& r, const BakeSettings& s, const eval::DepthChoice& c) {
  py::dict d;
  d["input"] = r.input;
  d["output"] = r.output;
  d["triangles"] = r.triangles;
  d["degenerate"] = r.degenerate;
  d["skipped_primitives"] = r.skipped_primitives;
  d["planes"] = r.planes;
  d["levels"] = r.levels;
  d["resolution"] = s.resolution;
  d["encoding"] = encoding_name(s.encoding);
  d["covering_similarity"] = r.covering_similarity;
  d["bytes"] = r.bytes;
  d["seconds"] = r.seconds;
  d["depth"] = eval::depth_choice_json<py::dict>(c);
  return d;
}

py::dict bake(const std::string& mesh_path, const std::string& out_path, const py::kwargs& kwargs) {
  eval::DepthMode mode;
  const BakeSettings s = bake_settings(kwargs, &mode);
  eval::DepthChoice choice;
  const BakeReport r = translate_tool_errors([&] {
    py::gil_scoped_release release;
    return eval::bake_file_choosing_depth(mesh_path, out_path, s, mode, &choice);
  });
  return report_dict(r, s, choice);
}

// The baker's mesh from numpy arrays: vertices (V, 3) of any real dtype (kept as double, as the
// file loaders keep them), triangles (T, 3) of any integer dtype.
Mesh mesh_from_arrays(const py::object& vertices, const py::object& triangles) {
  using Positions = py::array_t<double, py::array::c_style | py::array::forcecast>;
  using Indices = py::array_t<int64_t, py::array::c_style | py::array::forcecast>;
  const py::array v_in = py::array::ensure(vertices), t_in = py::array::ensure(triangles);
  if (!v_in || !t_in) {
    PyErr_Clear();
    throw py::value_error(std::string(!v_in ? "vertices" : "triangles") + ": expected an array");
  }
  const char t_kind = t_in.dtype().kind();
  if (t_kind != 'i' && t_kind != 'u') {
    throw py::value_error("triangles: expected an integer array, got dtype " +
                          std::string(py::str(t_in.dtype())));
  }
  const Positions v = Positions::ensure(v_in);
  const Indices t = Indices::ensure(t_in);
  if (!v) {
    PyErr_Clear();
    throw py::value_error("vertices: expected real numbers, got dtype " +
                          std::string(py::str(v_in.dtype())));
  }
  if (v.ndim() != 2 || v.shape(1) != 3) {
    throw py::value_error("vertices: expected shape (V, 3), got " +
                          std::string(py::str(py::tuple(v_in.attr("shape")))));
  }
  if (t.ndim() != 2 || t.shape(1) != 3) {
    throw py::value_error("triangles: expected shape (T, 3), got " +
                          std::string(py::str(py::tuple(t_in.attr("shape")))));
  }
  Mesh mesh;
  mesh.positions.resize(size_t(v.shape(0)));
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    mesh.positions[i] = {v.at(i, 0), v.at(i, 1), v.at(i, 2)};
  }
  mesh.triangles.resize(size_t(t.shape(0)));
  for (size_t i = 0; i < mesh.triangles.size(); ++i) {
    for (size_t k = 0; k < 3; ++k) {
      const int64_t index = t.at(i, k);
      if (index < 0 || index > int64_t(UINT32_MAX)) {
        throw py::value_error("triangles[" + std::to_string(i) + "]: vertex index " +
                              std::to_string(index) + " out of range (" +
                              std::to_string(mesh.positions.size()) + " vertices)");
      }
      mesh.triangles[i][k] = uint32_t(index);
    }
  }
  return mesh;
}

py::dict bake_mesh(const py::object& vertices, const py::object& triangles,
                   const std::string& out_path, const std::string& source_name,
                   uint64_t source_hash, const py::kwargs& kwargs) {
  eval::DepthMode mode;
  const BakeSettings s = bake_settings(kwargs, &mode);
  LoadedMesh loaded;
  loaded.mesh = mesh_from_arrays(vertices, triangles);
  loaded.source_name = source_name;
  loaded.source_hash = source_hash;
  try {
    validate_mesh(loaded.mesh, loaded.stats, "bake_mesh");
  } catch (const InputError& e) {  // the arrays are arguments, not a file
    throw py::value_error(e.what());
  }
  eval::DepthChoice choice;
  const BakeReport r = translate_tool_errors([&] {
    py::gil_scoped_release release;
    return eval::bake_mesh_file_choosing_depth(loaded, "<arrays>", out_path, s, mode, &choice);
  });
  return report_dict(r, s, choice);
}

py::dict export_exr(const std::string& pcso_path, const std::string& exr_path,
                    const std::string& compression, bool all_float) {
  ExrExportOptions options;
  options.all_float = all_float;
  if (!exr_compression_from_name(compression, &options.compression)) {
    throw py::value_error("compression: unknown '" + compression + "' (none, zip, piz)");
  }
  const ExrExportReport r = translate_tool_errors([&] {
    py::gil_scoped_release release;
    return export_exr_file(pcso_path, exr_path, options);
  });
  py::dict d;
  d["parts"] = r.parts;
  d["bytes"] = r.bytes;
  return d;
}

uint64_t import_exr(const std::string& exr_path, const std::string& pcso_path) {
  return translate_tool_errors([&] {
    py::gil_scoped_release release;
    return import_exr_file(exr_path, pcso_path);
  });
}

void verify(const std::string& path) {
  const VerifyResult r = [&] {
    py::gil_scoped_release release;
    return verify_asset(path);
  }();
  if (!r.ok) throw ModuleError(result_name(r.result), path + ": " + r.reason);
}

uint64_t checksum64(const py::object& data, uint64_t seed) {
  Py_buffer view;  // PyBUF_SIMPLE: contiguous bytes, else BufferError
  if (PyObject_GetBuffer(data.ptr(), &view, PyBUF_SIMPLE) != 0) throw py::error_already_set();
  const uint64_t hash = imp_checksum64(view.buf, size_t(view.len), seed);
  PyBuffer_Release(&view);
  return hash;
}

}  // namespace

void register_tools(py::module_& m) {
  m.def("bake", &bake, py::arg("mesh_path"), py::arg("out_path"),
        "Bakes the mesh file at mesh_path (OBJ, PLY, OFF, STL, glTF/GLB) into the impostor "
        "out_path, written atomically, as `pcso bake` does. Settings keywords: planes, "
        "resolution, levels, encoding ('bc4' by default, 'unorm8', 'unorm16', 'half', "
        "'float'), supersample, sigma_scale, threads, max_triangles, max_mesh_bytes. Returns "
        "the bake report as a dict "
        "(the keys of `pcso bake --json`). pcso.Error for a mesh the baker refuses "
        "(INPUT_ERROR) or a file it cannot write (IO_ERROR); ValueError for bad settings.");
  m.def("bake_mesh", &bake_mesh, py::arg("vertices"), py::arg("triangles"), py::arg("out_path"),
        py::kw_only(), py::arg("source_name") = "", py::arg("source_hash") = 0,
        "Bakes a mesh given as arrays: vertices (V, 3) real, triangles (T, 3) integer vertex "
        "indices. Validated as mesh files are (zero-area triangles dropped, unreferenced "
        "vertices removed); ValueError for bad shapes, dtypes, indices or non-finite "
        "positions. source_name and source_hash go into the bake record (a file bake stores "
        "the file's name and checksum64 of its bytes: pass them to get the same bytes). "
        "Settings keywords and the report as bake().");
  m.def("export_exr", &export_exr, py::arg("pcso_path"), py::arg("exr_path"), py::kw_only(),
        py::arg("compression") = "zip", py::arg("all_float") = false,
        "Writes the multi-part EXR view of the impostor pcso_path (one part per plane and "
        "level, verified first) to exr_path, atomically, as `pcso export-exr`. Returns "
        "{'parts': ..., 'bytes': ...}.");
  m.def("import_exr", &import_exr, py::arg("exr_path"), py::arg("pcso_path"),
        "Converts an EXR written by export_exr (possibly edited) back into the impostor "
        "pcso_path, atomically; an unedited export gives the original bytes back. Returns the "
        "bytes written. pcso.Error (EXR_ERROR) naming the part and attribute at fault.");
  m.def("verify", &verify, py::arg("path"),
        "Checks the impostor at path completely, as `pcso verify`: structure, the records "
        "checksum, every payload checksum and texel. Returns None; pcso.Error naming the file "
        "and the first problem (code IMP_ERROR_CHECKSUM, IMP_ERROR_TRUNCATED, ...) otherwise.");
  m.def("checksum64", &checksum64, py::arg("data"), py::arg("seed") = 0,
        "XXH64 of a bytes-like object: the format's checksum, and the source_hash a file bake "
        "records (checksum64 of the mesh file's bytes).");
}

}  // namespace pcso::python
