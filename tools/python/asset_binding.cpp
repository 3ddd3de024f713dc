// pcso.Asset: opening, introspection (info, planes, levels as numpy arrays) and queries.
#include <pybind11/stl.h>

#include <array>
#include <cstring>
#include <sstream>

#include "bindings.h"

namespace pcso::python {

namespace {

using Float3 = std::array<float, 3>;

Float3 float3(const float v[3]) {
  return {v[0], v[1], v[2]};
}

// imp_asset_info with its strings copied, so that it outlives the asset.
struct AssetInfo {
  imp_asset_info raw{};
  std::string source_name, tool_version;
};

std::string repr(const AssetInfo& i) {
  const imp_asset_info& r = i.raw;
  std::ostringstream s;
  s << "AssetInfo(version=" << r.version_major << "." << r.version_minor
    << ", file_size=" << r.file_size << ", planes=" << r.plane_count << ", levels=" << r.level_count
    << ", bbox_min=(" << r.bbox_min[0] << ", " << r.bbox_min[1] << ", " << r.bbox_min[2]
    << "), bbox_max=(" << r.bbox_max[0] << ", " << r.bbox_max[1] << ", " << r.bbox_max[2]
    << "), covering_similarity=" << r.covering_similarity << ", source_name='" << i.source_name
    << "', triangles=" << r.triangle_count << ", resolution=" << r.setting_resolution
    << ", encoding=" << r.setting_encoding << ", tool_version='" << i.tool_version << "')";
  return s.str();
}

std::string repr(const imp_plane_info& p) {
  std::ostringstream s;
  s << "PlaneInfo(normal=(" << p.normal[0] << ", " << p.normal[1] << ", " << p.normal[2]
    << "), covered_area=" << p.covered_area << ")";
  return s.str();
}

std::string repr(const imp_level_info& l) {
  std::ostringstream s;
  s << "LevelInfo(plane=" << l.plane << ", level=" << l.level << ", width=" << l.width
    << ", height=" << l.height << ", encoding=" << l.encoding << ", texel_size=" << l.texel_size
    << ", blur_radius=" << l.blur_radius << ")";
  return s.str();
}

bool host_is_little_endian() {
  const uint16_t one = 1;
  uint8_t first;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

// A level's coverage as float32 (height, width): a read-only view of the mapping when the
// texels are stored as aligned little-endian float32, a decoded (writable) copy otherwise.
py::array level_array(const SharedAsset& asset, uint32_t plane, uint32_t level) {
  const imp_level_info li = asset->level(plane, level);
  const std::array<py::ssize_t, 2> shape{li.height, li.width};
  const bool viewable = li.encoding == IMP_ENCODING_FLOAT && host_is_little_endian() &&
                        reinterpret_cast<uintptr_t>(li.payload) % alignof(float) == 0;
  if (viewable) {
    // The capsule owns a reference to the asset: the mapping outlives `del asset`.
    py::capsule owner(new SharedAsset(asset), [](void* p) { delete static_cast<SharedAsset*>(p); });
    py::array_t<float> view(shape, static_cast<const float*>(li.payload), owner);
    view.attr("setflags")(py::arg("write") = false);
    return std::move(view);
  }
  py::array_t<float> copy(shape);
  for (uint32_t row = 0; row < li.height; ++row) {
    const imp_result r =
        imp_level_decode_row(asset->get(), plane, level, row, copy.mutable_data(row, 0));
    if (r != IMP_OK) throw impostor::Error(r, "imp_level_decode_row: " + result_name(r));
  }
  return std::move(copy);
}

AssetObject open_asset(const std::string& path, bool verify, bool decode) {
  imp_open_options options = imp_open_options_default();
  if (verify) options.flags |= IMP_OPEN_VERIFY_PAYLOADS;
  if (decode) options.flags |= IMP_OPEN_DECODE_BLOCKS;
  impostor::Asset asset = [&] {
    py::gil_scoped_release release;  // a verified open reads the whole file
    return impostor::Asset::open_file(path, options);
  }();
  return AssetObject(std::make_shared<const impostor::Asset>(std::move(asset)), path);
}

void register_info_types(py::module_& m) {
  py::class_<AssetInfo>(m, "AssetInfo",
                        "What an asset's header and bake record say (imp_asset_info). Settings "
                        "are what the baker was asked for.")
      .def_property_readonly(
          "version_major", [](const AssetInfo& i) { return i.raw.version_major; },
          "Major version of the file format")
      .def_property_readonly(
          "version_minor", [](const AssetInfo& i) { return i.raw.version_minor; },
          "Minor version of the file format")
      .def_property_readonly(
          "file_size", [](const AssetInfo& i) { return i.raw.file_size; }, "Bytes")
      .def_property_readonly(
          "records_checksum", [](const AssetInfo& i) { return i.raw.records_checksum; },
          "XXH64 of the header and records, as stored (and verified at open)")
      .def_property_readonly(
          "plane_count", [](const AssetInfo& i) { return i.raw.plane_count; },
          "Number of cross-section planes")
      .def_property_readonly(
          "level_count", [](const AssetInfo& i) { return i.raw.level_count; },
          "Pyramid levels per plane")
      .def_property_readonly(
          "bbox_min", [](const AssetInfo& i) { return float3(i.raw.bbox_min); },
          "Lower corner of the mesh's bounding box, object space")
      .def_property_readonly(
          "bbox_max", [](const AssetInfo& i) { return float3(i.raw.bbox_max); },
          "Upper corner of the mesh's bounding box, object space")
      .def_property_readonly(
          "center", [](const AssetInfo& i) { return float3(i.raw.center); },
          "Where every plane passes through (the box centre)")
      .def_property_readonly(
          "kernel_rule", [](const AssetInfo& i) { return i.raw.kernel_rule; },
          "Blur kernel rule (1: Gaussian of radius 2^(i-1) level-0 texels at level i)")
      .def_property_readonly(
          "sigma_scale", [](const AssetInfo& i) { return i.raw.sigma_scale; },
          "sigma_i = sigma_scale * blur radius")
      .def_property_readonly(
          "covering_similarity", [](const AssetInfo& i) { return i.raw.covering_similarity; },
          "Minimum over directions of the best |dot(d, n)|")
      .def_readonly("source_name", &AssetInfo::source_name, "Mesh file name, may be ''")
      .def_property_readonly(
          "source_hash", [](const AssetInfo& i) { return i.raw.source_hash; },
          "XXH64 of the mesh file's bytes")
      .def_property_readonly(
          "triangle_count", [](const AssetInfo& i) { return i.raw.triangle_count; },
          "Triangles baked")
      .def_property_readonly(
          "degenerate_count", [](const AssetInfo& i) { return i.raw.degenerate_count; },
          "Zero-area triangles dropped by the baker")
      .def_property_readonly(
          "skipped_primitives", [](const AssetInfo& i) { return i.raw.skipped_primitives; },
          "glTF point and line primitives skipped")
      .def_property_readonly(
          "setting_planes", [](const AssetInfo& i) { return i.raw.setting_planes; },
          "Planes the baker was asked for")
      .def_property_readonly(
          "setting_resolution", [](const AssetInfo& i) { return i.raw.setting_resolution; },
          "Level-0 texels along the longer side of each plane's extent")
      .def_property_readonly(
          "setting_levels", [](const AssetInfo& i) { return i.raw.setting_levels; },
          "Levels per plane")
      .def_property_readonly(
          "setting_encoding", [](const AssetInfo& i) { return i.raw.setting_encoding; },
          "Texel encoding (ENCODING_UNORM8, ENCODING_UNORM16, ENCODING_HALF, ENCODING_FLOAT, "
          "ENCODING_BC4)")
      .def_property_readonly(
          "setting_supersample", [](const AssetInfo& i) { return i.raw.setting_supersample; },
          "Rasterizer sub-rows per texel")
      .def_readonly("tool_version", &AssetInfo::tool_version, "The producer, e.g. 'pcso 0.1.0'")
      .def("__repr__", [](const AssetInfo& i) { return repr(i); });

  py::class_<imp_plane_info>(m, "PlaneInfo", "One cross-section plane (imp_plane_info).")
      .def_property_readonly(
          "normal", [](const imp_plane_info& p) { return float3(p.normal); },
          "Unit normal; the plane serves normal and -normal")
      .def_property_readonly(
          "axis_u", [](const imp_plane_info& p) { return float3(p.axis_u); },
          "Unit axis along which texel columns grow")
      .def_property_readonly(
          "axis_v", [](const imp_plane_info& p) { return float3(p.axis_v); },
          "Unit axis along which rows grow")
      .def_readonly("covered_area", &imp_plane_info::covered_area,
                    "Integral of level-0 coverage, length units squared")
      .def("__repr__", [](const imp_plane_info& p) { return repr(p); });

  py::class_<imp_level_info>(m, "LevelInfo",
                             "One pyramid level's grid and encoding (imp_level_info).")
      .def_readonly("plane", &imp_level_info::plane, "Plane index")
      .def_readonly("level", &imp_level_info::level, "Level index")
      .def_readonly("width", &imp_level_info::width, "Texels along axis_u")
      .def_readonly("height", &imp_level_info::height, "Texels along axis_v")
      .def_readonly("encoding", &imp_level_info::encoding, "Texel encoding (ENCODING_*)")
      .def_readonly("bytes_per_texel", &imp_level_info::bytes_per_texel, "Stored bytes per texel")
      .def_readonly("origin_u", &imp_level_info::origin_u,
                    "Plane coordinate u of the outer corner of texel (0, 0)")
      .def_readonly("origin_v", &imp_level_info::origin_v,
                    "Plane coordinate v of the outer corner of texel (0, 0)")
      .def_readonly("texel_size", &imp_level_info::texel_size, "Length units per texel")
      .def_readonly("blur_radius", &imp_level_info::blur_radius, "Length units, 0 at level 0")
      .def_readonly("sigma", &imp_level_info::sigma, "Gaussian sigma, length units")
      .def_readonly("payload_offset", &imp_level_info::payload_offset, "Byte offset in the file")
      .def_readonly("payload_size", &imp_level_info::payload_size, "Bytes")
      .def_readonly("payload_checksum", &imp_level_info::payload_checksum, "XXH64 of the payload")
      .def("__repr__", [](const imp_level_info& l) { return repr(l); });
}

AssetInfo asset_info(const impostor::Asset& asset) {
  AssetInfo i;
  i.raw = asset.info();
  i.source_name = i.raw.source_name;
  i.tool_version = i.raw.tool_version;
  i.raw.source_name = i.raw.tool_version = nullptr;  // the copies above outlive the asset
  return i;
}

std::vector<imp_plane_info> plane_infos(const impostor::Asset& asset) {
  std::vector<imp_plane_info> planes(asset.info().plane_count);
  for (uint32_t p = 0; p < planes.size(); ++p) planes[p] = asset.plane(p);
  return planes;
}

imp_result asset_spheres(const void* asset, const imp_query_config* config, const float* a,
                         const float* ra, size_t ra_stride, const float* b, const float* rb,
                         size_t rb_stride, size_t count, float* visibility, uint32_t* flags,
                         float* sigma, size_t* bad_shaft) {
  return imp_asset_query_spheres_sigma(static_cast<const imp_asset*>(asset), config, a, ra,
                                       ra_stride, b, rb, rb_stride, count, visibility, flags, sigma,
                                       bad_shaft);
}

}  // namespace

const SharedAsset& AssetObject::shared() const {
  if (!asset_)
    throw ModuleError(result_name(IMP_ERROR_INVALID_ARGUMENT), path_ + ": the asset is closed");
  return asset_;
}

void register_asset(py::module_& m) {
  register_info_types(m);
  py::class_<AssetObject> asset(m, "Asset",
                                "An open, validated .pcso impostor (libimpostor's imp_asset).\n\n"
                                "Open with Asset.open(path). Level arrays and scenes keep the file "
                                "mapped while they live, even after close() or del.");
  asset
      .def_static("open", &open_asset, py::arg("path"), py::arg("verify") = false,
                  py::arg("decode") = false,
                  "Opens and validates the .pcso file at path. verify=True also checks every "
                  "level's payload checksum and texel values (IMP_OPEN_VERIFY_PAYLOADS). "
                  "decode=True decodes BC4 levels into memory once (IMP_OPEN_DECODE_BLOCKS): "
                  "the same answers bit for bit, queried at UNORM8 speed, for one byte a texel. "
                  "Raises pcso.Error naming the file and what is wrong.")
      .def_property_readonly("path", &AssetObject::path, "The path it was opened from")
      .def_property_readonly("closed", &AssetObject::closed, "True after close()")
      .def_property_readonly(
          "info", [](const AssetObject& a) { return asset_info(a.get()); },
          "The header and bake record (AssetInfo)")
      .def_property_readonly(
          "planes", [](const AssetObject& a) { return plane_infos(a.get()); },
          "The planes (a list of PlaneInfo, in file order)")
      .def(
          "level_info",
          [](const AssetObject& a, uint32_t plane, uint32_t level) {
            return a.get().level(plane, level);
          },
          py::arg("plane"), py::arg("level"),
          "The grid and encoding of one level (LevelInfo); pcso.Error "
          "(IMP_ERROR_OUT_OF_RANGE) past the ends.")
      .def(
          "level",
          [](const AssetObject& a, uint32_t plane, uint32_t level) {
            return level_array(a.shared(), plane, level);
          },
          py::arg("plane"), py::arg("level"),
          "Coverage of one level as a float32 array of shape (height, width), row 0 first. A "
          "read-only view of the file's mapping when the level is stored as float32 (no "
          "copy; it keeps the asset open), a decoded copy for the other encodings.")
      .def(
          "similarity_threshold",
          [](const AssetObject& a, const py::kwargs& config) {
            const imp_query_config c = query_config(config, false);
            return a.get().similarity_threshold(&c);
          },
          "The similarity threshold queries with these config keywords use (what the "
          "automatic threshold resolves to for this asset).")
      .def(
          "end_inside",
          [](const AssetObject& a, const Float3& center, float radius) {
            return a.get().end_inside(center, radius);
          },
          py::arg("center"), py::arg("radius") = 0.0f,
          "Would a shaft with an end here (a ball of `radius` about `center`, object space) be "
          "flagged FLAG_ENDPOINT_INSIDE, if it meets the asset? The query's own test "
          "(imp_asset_end_inside): the ball reaches into a leaf's box and the polytope that "
          "bounds its mesh.")
      .def("close", &AssetObject::close,
           "Releases this handle; arrays and scenes that use the asset keep it open until "
           "they go. Using a closed Asset raises pcso.Error.")
      .def("__enter__", [](py::object self) { return self; })
      .def(
          "__exit__", [](AssetObject& a, const py::args&) { a.close(); }, "Closes the asset")
      .def("__repr__", [](const AssetObject& a) {
        return "<pcso.Asset '" + a.path() + "'" + (a.closed() ? " (closed)>" : ">");
      });
  def_query(asset, false,
            "Visibility of N shafts in the asset's object space.\n\n"
            "a, b: (N, 3) end points; ra, rb: (N,) radii or scalars. Both radii 0: point to "
            "point; one 0: point to sphere, from the point; both > 0: sphere to sphere. "
            "Returns (visibility float32 (N,), flags uint32 (N,)), and with sigma=True a third "
            "array, the predicted RMS error of each answer (float32 (N,)). threads=0 uses every "
            "hardware thread; answers do not depend on it. Config keywords: "
            "similarity_threshold, level_selection, fallback, fallback_plane_count, wide_rule, "
            "weighting (imp_query_config).",
            [](const AssetObject& a, const ShaftArrays& shafts, const imp_query_config& config,
               int threads, bool sigma) {
              const SharedAsset shared = a.shared();  // alive for the whole query
              return run_query(shafts, shared->get(), &asset_spheres, config, threads, sigma);
            });
}

}  // namespace pcso::python
