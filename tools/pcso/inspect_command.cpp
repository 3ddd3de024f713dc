// `pcso inspect ASSET [--json] [--contact-sheet OUT.png [--channel depth]]`
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "commands.h"
#include "contact_sheet.h"
#include "impostor/impostor.hpp"
#include "texel_encoding.h"

namespace pcso::cli {
namespace {

struct InspectOptions {
  std::string asset;
  bool json = false;
  std::string contact_sheet;
  uint32_t cell_size = 128;
  std::string font;
  std::string channel = "coverage";
};

constexpr double kPi = 3.14159265358979323846;

std::string hex64(uint64_t v) {
  char buffer[24];
  std::snprintf(buffer, sizeof buffer, "%016" PRIx64, v);
  return buffer;
}

nlohmann::ordered_json vec(const float v[3]) {
  return {v[0], v[1], v[2]};
}

const char* kernel_name(uint32_t rule) {
  return rule == IMP_KERNEL_GAUSS_POW2 ? "gauss_pow2" : "unknown";
}

// Worst-case angle from a direction to its nearest plane normal, in degrees.
double covering_angle(float similarity) {
  return std::acos(std::fmin(1.0, std::fmax(0.0, double(similarity)))) * 180.0 / kPi;
}

// Payload bytes of every level node n stores: coverage, and depth channel (format 2.2).
struct PayloadBytes {
  uint64_t coverage = 0, depth = 0;
};
PayloadBytes node_payload_bytes(const imp_asset* asset, uint32_t n, const imp_node_info& node,
                                uint32_t plane_count) {
  PayloadBytes bytes;
  for (uint32_t p = 0; p < plane_count; ++p) {
    for (uint32_t l = node.level_begin; l < node.level_end; ++l) {
      imp_level_info level;
      if (imp_node_get_level(asset, n, p, l, &level) == IMP_OK)
        bytes.coverage += level.payload_size;
      imp_depth_info depth;
      if (imp_node_get_depth(asset, n, p, l, &depth) == IMP_OK) bytes.depth += depth.payload_size;
    }
  }
  return bytes;
}

// The node table, depth-first order kept as stored (children after parents), with each
// node's depth so the text view can indent the tree.
nlohmann::ordered_json describe_nodes(const imp_asset* asset, uint32_t plane_count) {
  const uint32_t count = imp_asset_node_count(asset);
  std::vector<uint32_t> depth(count, 0);
  nlohmann::ordered_json nodes = nlohmann::ordered_json::array();
  for (uint32_t n = 0; n < count; ++n) {
    imp_node_info node{};
    node.struct_size = sizeof node;
    imp_asset_get_node(asset, n, &node);
    for (uint32_t c = node.first_child; c < node.first_child + node.child_count; ++c) {
      depth[c] = depth[n] + 1;  // validated: children come after their parent
    }
    nlohmann::ordered_json areas = nlohmann::ordered_json::array();
    for (uint32_t p = 0; p < plane_count; ++p) {
      imp_plane_info plane;
      imp_node_get_plane(asset, n, p, &plane);
      areas.push_back(plane.covered_area);
    }
    const PayloadBytes bytes = node_payload_bytes(asset, n, node, plane_count);
    nodes.push_back({{"node", n},
                     {"depth", depth[n]},
                     {"first_child", node.first_child},
                     {"child_count", node.child_count},
                     {"levels", {node.level_begin, node.level_end}},
                     {"cutover_radius", node.cutover_radius},
                     {"triangles", node.triangle_count},
                     {"bbox_min", vec(node.bbox_min)},
                     {"bbox_max", vec(node.bbox_max)},
                     {"center", vec(node.center)},
                     {"payload_bytes", bytes.coverage + bytes.depth},
                     {"depth_payload_bytes", bytes.depth},
                     {"covered_areas", areas}});
  }
  return nodes;
}

nlohmann::ordered_json describe(const imp_asset* asset, const std::string& path) {
  imp_asset_info info;
  imp_asset_get_info(asset, &info);
  nlohmann::ordered_json j;
  j["path"] = path;
  j["file_size"] = info.file_size;
  j["format_version"] =
      std::to_string(info.version_major) + "." + std::to_string(info.version_minor);
  j["records_checksum"] = hex64(info.records_checksum);
  j["plane_count"] = info.plane_count;
  j["level_count"] = info.level_count;
  j["bbox_min"] = vec(info.bbox_min);
  j["bbox_max"] = vec(info.bbox_max);
  j["center"] = vec(info.center);
  j["kernel_rule"] = kernel_name(info.kernel_rule);
  j["sigma_scale"] = info.sigma_scale;
  j["covering_similarity"] = info.covering_similarity;
  j["covering_angle_degrees"] = covering_angle(info.covering_similarity);
  j["source"] = {{"name", info.source_name},
                 {"hash", hex64(info.source_hash)},
                 {"triangles", info.triangle_count},
                 {"degenerate_dropped", info.degenerate_count},
                 {"primitives_skipped", info.skipped_primitives}};
  j["settings"] = {{"planes", info.setting_planes},
                   {"resolution", info.setting_resolution},
                   {"levels", info.setting_levels},
                   {"encoding", encoding_name(info.setting_encoding)},
                   {"supersample", info.setting_supersample}};
  j["tool_version"] = info.tool_version;
  // The planes and levels of node 0 (the whole mesh); "nodes" describes every node.
  imp_node_info root{};
  root.struct_size = sizeof root;
  imp_asset_get_node(asset, 0, &root);
  nlohmann::ordered_json planes = nlohmann::ordered_json::array();
  for (uint32_t p = 0; p < info.plane_count; ++p) {
    imp_plane_info plane;
    imp_asset_get_plane(asset, p, &plane);
    nlohmann::ordered_json levels = nlohmann::ordered_json::array();
    for (uint32_t l = root.level_begin; l < root.level_end; ++l) {
      imp_level_info level;
      imp_asset_get_level(asset, p, l, &level);
      imp_depth_info depth{};
      const bool has_depth = imp_node_get_depth(asset, 0, p, l, &depth) == IMP_OK;
      levels.push_back({{"level", l},
                        {"width", level.width},
                        {"height", level.height},
                        {"encoding", encoding_name(level.encoding)},
                        {"origin", {level.origin_u, level.origin_v}},
                        {"texel_size", level.texel_size},
                        {"blur_radius", level.blur_radius},
                        {"sigma", level.sigma},
                        {"bytes", level.payload_size},
                        {"checksum", hex64(level.payload_checksum)},
                        {"depth_bytes", has_depth ? depth.payload_size : 0},
                        {"depth_checksum", has_depth ? hex64(depth.payload_checksum) : ""},
                        {"depth_range", has_depth ? depth.depth_range : 0.0f}});
    }
    planes.push_back({{"plane", p},
                      {"normal", vec(plane.normal)},
                      {"axis_u", vec(plane.axis_u)},
                      {"axis_v", vec(plane.axis_v)},
                      {"covered_area", plane.covered_area},
                      {"levels", levels}});
  }
  const nlohmann::ordered_json nodes = describe_nodes(asset, info.plane_count);
  uint64_t payload_bytes = 0, depth_bytes = 0;
  for (const auto& node : nodes) {
    payload_bytes += node["payload_bytes"].get<uint64_t>();
    depth_bytes += node["depth_payload_bytes"].get<uint64_t>();
  }
  j["payload_bytes"] = payload_bytes;
  j["depth_payload_bytes"] = depth_bytes;
  j["node_count"] = nodes.size();
  j["nodes"] = nodes;
  j["planes"] = planes;
  return j;
}

void print_text(const nlohmann::ordered_json& j) {
  auto f = [](const nlohmann::ordered_json& v) { return v.get<double>(); };
  auto v3 = [&](const nlohmann::ordered_json& v) {
    char buffer[96];
    std::snprintf(buffer, sizeof buffer, "(%.6g, %.6g, %.6g)", f(v[0]), f(v[1]), f(v[2]));
    return std::string(buffer);
  };
  const auto& src = j["source"];
  const auto& set = j["settings"];
  std::printf("%s: %llu bytes, format %s, records checksum %s\n",
              j["path"].get<std::string>().c_str(), j["file_size"].get<unsigned long long>(),
              j["format_version"].get<std::string>().c_str(),
              j["records_checksum"].get<std::string>().c_str());
  std::printf(
      "  source     %s (hash %s), %llu triangles, %llu degenerate dropped, %u primitives "
      "skipped\n",
      src["name"].get<std::string>().empty() ? "(unnamed)" : src["name"].get<std::string>().c_str(),
      src["hash"].get<std::string>().c_str(), src["triangles"].get<unsigned long long>(),
      src["degenerate_dropped"].get<unsigned long long>(),
      src["primitives_skipped"].get<unsigned>());
  std::printf("  baked by   %s: %u planes, resolution %u, %u levels, %s, supersample %u\n",
              j["tool_version"].get<std::string>().c_str(), set["planes"].get<unsigned>(),
              set["resolution"].get<unsigned>(), set["levels"].get<unsigned>(),
              set["encoding"].get<std::string>().c_str(), set["supersample"].get<unsigned>());
  std::printf("  bbox       %s .. %s, centre %s\n", v3(j["bbox_min"]).c_str(),
              v3(j["bbox_max"]).c_str(), v3(j["center"]).c_str());
  std::printf("  kernel     %s, sigma = %.4g x blur radius\n",
              j["kernel_rule"].get<std::string>().c_str(), f(j["sigma_scale"]));
  std::printf("  covering   similarity %.4f (worst direction %.1f degrees from every normal)\n",
              f(j["covering_similarity"]), f(j["covering_angle_degrees"]));
  std::printf("  layout     %u planes x %u levels, %zu node%s, %llu payload bytes\n",
              j["plane_count"].get<unsigned>(), j["level_count"].get<unsigned>(), j["nodes"].size(),
              j["nodes"].size() == 1 ? "" : "s", j["payload_bytes"].get<unsigned long long>());
  const uint64_t depth = j["depth_payload_bytes"].get<uint64_t>();
  if (depth > 0) {
    const uint64_t coverage = j["payload_bytes"].get<uint64_t>() - depth;
    std::printf("  depth      %llu of them the depth channel, %.1f %% of the %llu coverage bytes\n",
                static_cast<unsigned long long>(depth), 100.0 * double(depth) / double(coverage),
                static_cast<unsigned long long>(coverage));
  }
  if (j["nodes"].size() > 1) {
    std::printf("  node tree  (levels stored, cut-over radius, triangles, payload bytes, box)\n");
    for (const auto& node : j["nodes"]) {
      const std::string indent(2 * node["depth"].get<size_t>(), ' ');
      std::printf(
          "  %snode %u  levels [%u, %u)  cut-over %.6g  %llu triangles  %llu bytes  %s .. %s",
          indent.c_str(), node["node"].get<unsigned>(), node["levels"][0].get<unsigned>(),
          node["levels"][1].get<unsigned>(), f(node["cutover_radius"]),
          node["triangles"].get<unsigned long long>(),
          node["payload_bytes"].get<unsigned long long>(), v3(node["bbox_min"]).c_str(),
          v3(node["bbox_max"]).c_str());
      if (node["child_count"].get<unsigned>() > 0) {
        std::printf("  children [%u, %u)", node["first_child"].get<unsigned>(),
                    node["first_child"].get<unsigned>() + node["child_count"].get<unsigned>());
      }
      std::printf("\n");
    }
    std::printf("node 0 (the whole mesh):\n");
  }
  for (const auto& plane : j["planes"]) {
    std::printf("plane %02u  normal %s  covered area %.6g\n", plane["plane"].get<unsigned>(),
                v3(plane["normal"]).c_str(), f(plane["covered_area"]));
    std::printf(
        "  level  size         encoding  texel size   blur radius  sigma        bytes   depth "
        "bytes\n");
    for (const auto& level : plane["levels"]) {
      char size[32];
      std::snprintf(size, sizeof size, "%ux%u", level["width"].get<unsigned>(),
                    level["height"].get<unsigned>());
      std::printf(
          "  %-5u  %-11s  %-8s  %-11.6g  %-11.6g  %-11.6g  %-6llu  %llu\n",
          level["level"].get<unsigned>(), size, level["encoding"].get<std::string>().c_str(),
          f(level["texel_size"]), f(level["blur_radius"]), f(level["sigma"]),
          level["bytes"].get<unsigned long long>(), level["depth_bytes"].get<unsigned long long>());
    }
  }
}

int run_inspect(const InspectOptions& o) {
  impostor::Asset asset;
  try {
    asset = impostor::Asset::open_file(o.asset);
  } catch (const impostor::Error& e) {
    std::fprintf(stderr, "pcso inspect: error: %s\n", e.what());
    return 1;
  }
  nlohmann::ordered_json j = describe(asset.get(), o.asset);
  if (!o.contact_sheet.empty()) {
    try {
      ContactSheetOptions sheet;
      sheet.cell_size = o.cell_size;
      sheet.font = o.font;
      sheet.depth = o.channel == "depth";
      const ContactSheetReport r = write_contact_sheet(asset.get(), o.contact_sheet, sheet);
      j["contact_sheet"] = {{"path", o.contact_sheet},
                            {"width", r.width},
                            {"height", r.height},
                            {"text_labels", r.text_labels}};
      if (!r.text_labels) {
        std::fprintf(stderr, "pcso inspect: note: %s; labels drawn as tick marks\n",
                     r.font_note.c_str());
      }
    } catch (const std::exception& e) {
      std::fprintf(stderr, "pcso inspect: error: %s\n", e.what());
      return 1;
    }
  }
  if (o.json) {
    std::printf("%s\n", j.dump().c_str());
  } else {
    print_text(j);
    if (j.contains("contact_sheet")) {
      std::printf("contact sheet: %s (%ux%u)\n", o.contact_sheet.c_str(),
                  j["contact_sheet"]["width"].get<unsigned>(),
                  j["contact_sheet"]["height"].get<unsigned>());
    }
  }
  return 0;
}

}  // namespace

void register_inspect(CLI::App& app, int* status) {
  auto opts = std::make_shared<InspectOptions>();
  CLI::App* cmd = app.add_subcommand(
      "inspect", "Describe a .pcso: header, planes, levels, bake settings; draw a contact sheet");
  cmd->add_option("asset", opts->asset, ".pcso file")->required()->check(CLI::ExistingFile);
  cmd->add_flag("--json", opts->json, "Print one JSON document instead of text");
  cmd->add_option("--contact-sheet", opts->contact_sheet,
                  "Also write every plane (rows) and level (columns) into one picture (.png, ...)");
  cmd->add_option("--cell-size", opts->cell_size, "Contact sheet cell size in pixels")
      ->capture_default_str()
      ->check(CLI::Range(16, 1024));
  cmd->add_option("--channel", opts->channel,
                  "What the contact sheet draws: coverage, or depth (format 2.2 with depth: d / c, "
                  "the mean depth along the normal from -h black to +h white)")
      ->capture_default_str()
      ->check(CLI::IsMember({"coverage", "depth"}));
  cmd->add_option("--font", opts->font,
                  "Font name or .ttf path for the labels (default: OpenImageIO's, then DejaVu "
                  "Sans; tick marks when none loads)");
  cmd->callback([opts, status] { *status = run_inspect(*opts); });
}

}  // namespace pcso::cli
