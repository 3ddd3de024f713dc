// The EXR view of impostors (tools/exr): export and import round trips for every encoding, the
// multi-part layout as OpenEXR itself reads it, refusals of damaged or edited EXRs, `pcso
// verify` on damaged assets, contact sheets, and the real `pcso` binary where it is built.
#include <ImfChannelList.h>
#include <ImfFloatAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputPart.h>
#include <ImfIntAttribute.h>
#include <ImfMultiPartInputFile.h>
#include <ImfMultiPartOutputFile.h>
#include <ImfOutputPart.h>
#include <ImfStringAttribute.h>
#include <ImfVecAttribute.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "asset_verify.h"
#include "atomic_file.h"
#include "bake.h"
#include "contact_sheet.h"
#include "exr_layers.h"
#include "impostor/impostor.h"
#include "node_trees.h"
#include "pcso_format.h"
#include "run_tool.h"
#include "testdata.h"
#include "texel_encoding.h"

namespace pcso {
namespace {

namespace fs = std::filesystem;

// ---- a small impostor ------------------------------------------------------------------

void add_box(Mesh& m, Vec3 lo, Vec3 hi) {
  const uint32_t b = static_cast<uint32_t>(m.positions.size());
  for (int i = 0; i < 8; ++i) {
    m.positions.push_back({i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z});
  }
  const uint32_t faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : faces) {
    m.triangles.push_back({b + f[0], b + f[1], b + f[2]});
    m.triangles.push_back({b + f[0], b + f[2], b + f[3]});
  }
}

// A box and a thin slab beside it: silhouettes that differ from plane to plane, partial
// coverage along every edge.
LoadedMesh test_mesh() {
  LoadedMesh loaded;
  add_box(loaded.mesh, {-1.0, -0.5, -0.3}, {0.4, 0.7, 0.9});
  add_box(loaded.mesh, {0.6, -0.9, -0.6}, {0.75, 0.8, 0.2});
  loaded.source_name = "two-boxes.obj";
  loaded.source_hash = 0x0123456789abcdefull;
  return loaded;
}

BakeSettings small_settings(uint32_t encoding, uint32_t format_major = 1) {
  BakeSettings s;
  s.format_major = format_major;
  s.planes = 4;
  s.resolution = 24;
  s.levels = 5;
  s.encoding = encoding;
  s.depth = false;  // the depth channel (format 2.2) has tests of its own
  s.supersample = 4;
  return s;
}

constexpr uint32_t kPlanes = 4, kLevels = 5;

// The layout tests below read a 1.x export (parts planePP.levelL); 2.0 exports have tests of
// their own.
std::string write_asset(const fs::path& dir, const std::string& name, uint32_t encoding,
                        uint32_t format_major = 1) {
  const std::string path = (dir / name).string();
  write_file_atomic(path, bake_impostor(test_mesh(), small_settings(encoding, format_major)));
  return path;
}

using AssetPtr = std::unique_ptr<imp_asset, void (*)(imp_asset*)>;

AssetPtr open_asset(const std::string& path) {
  imp_asset* a = nullptr;
  char err[256];
  EXPECT_EQ(imp_asset_open_file(path.c_str(), nullptr, &a, err, sizeof err), IMP_OK) << err;
  return AssetPtr(a, imp_asset_close);
}

std::string exr_error(const std::string& exr_path) {
  try {
    pcso_from_exr(exr_path);
  } catch (const ExrError& e) {
    return e.what();
  }
  return "(accepted)";
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

// ---- crafting EXRs with OpenEXR's own API -------------------------------------------------

// Header::erase of OpenEXR 3.1 (Debian 12) drops an attribute without deleting it, which
// LeakSanitizer reports (fixed upstream in 3.2, AcademySoftwareFoundation/openexr#1520): the
// header is rebuilt without it instead. For attributes a default Imf::Header does not have.
void erase_attribute(Imf::Header& header, const char* name) {
  Imf::Header rebuilt;
  for (Imf::Header::ConstIterator it = header.begin(); it != header.end(); ++it) {
    if (std::strcmp(it.name(), name) != 0) rebuilt.insert(it.name(), it.attribute());
  }
  header = rebuilt;
}

struct Part {
  Imf::Header header;
  int width = 0, height = 0;
  std::vector<float> pixels;
  std::vector<float> z;  // channel Z of a depth part; empty: none
};

std::vector<Part> read_parts(const std::string& path) {
  Imf::MultiPartInputFile file(path.c_str());
  std::vector<Part> parts;
  for (int i = 0; i < file.parts(); ++i) {
    Part part;
    part.header = file.header(i);
    const Imath::Box2i w = part.header.dataWindow();
    part.width = w.max.x - w.min.x + 1;
    part.height = w.max.y - w.min.y + 1;
    part.pixels.assign(size_t(part.width) * part.height, 0.0f);
    Imf::InputPart in(file, i);
    Imf::FrameBuffer frame;
    frame.insert("Y", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(part.pixels.data()),
                                 sizeof(float), sizeof(float) * part.width));
    if (part.header.channels().findChannel("Z") != nullptr) {
      part.z.assign(part.pixels.size(), 0.0f);
      frame.insert("Z", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(part.z.data()),
                                   sizeof(float), sizeof(float) * part.width));
    }
    in.setFrameBuffer(frame);
    in.readPixels(w.min.y, w.max.y);
    parts.push_back(std::move(part));
  }
  return parts;
}

void write_parts(const std::string& path, std::vector<Part> parts) {
  std::vector<Imf::Header> headers;
  for (Part& p : parts) {
    erase_attribute(p.header, "chunkCount");
    p.header.dataWindow() = Imath::Box2i(Imath::V2i(0, 0), Imath::V2i(p.width - 1, p.height - 1));
    p.header.channels() = Imf::ChannelList();
    p.header.channels().insert("Y", Imf::Channel(Imf::FLOAT));  // every value kept exactly
    if (!p.z.empty()) p.header.channels().insert("Z", Imf::Channel(Imf::FLOAT));
    headers.push_back(p.header);
  }
  Imf::MultiPartOutputFile file(path.c_str(), headers.data(), static_cast<int>(headers.size()));
  for (size_t i = 0; i < parts.size(); ++i) {
    Imf::OutputPart out(file, static_cast<int>(i));
    Imf::FrameBuffer frame;
    frame.insert("Y", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(parts[i].pixels.data()),
                                 sizeof(float), sizeof(float) * parts[i].width));
    if (!parts[i].z.empty()) {
      frame.insert("Z", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(parts[i].z.data()),
                                   sizeof(float), sizeof(float) * parts[i].width));
    }
    out.setFrameBuffer(frame);
    out.writePixels(parts[i].height);
  }
}

Part& find_part(std::vector<Part>& parts, const std::string& name) {
  for (Part& p : parts) {
    if (p.header.name() == name) return p;
  }
  throw std::runtime_error("no part " + name);
}

class ExrTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::scratch_dir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    asset_ = write_fixture_asset();
    exr_ = (dir_ / "asset.exr").string();
    export_exr_file(asset_, exr_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // The asset the tests export: a 1.0 unorm8 bake.
  virtual std::string write_fixture_asset() {
    return write_asset(dir_, "asset.pcso", PCSO_ENCODING_UNORM8);
  }

  // Rewrites the export with `edit` applied, returns the new file's path.
  std::string craft(const std::string& name, const std::function<void(std::vector<Part>&)>& edit) {
    std::vector<Part> parts = read_parts(exr_);
    edit(parts);
    const std::string path = (dir_ / name).string();
    write_parts(path, std::move(parts));
    return path;
  }

  fs::path dir_;
  std::string asset_, exr_;
};

// ---- round trips ------------------------------------------------------------------------

struct RoundTripCase {
  uint32_t encoding;
  bool all_float;
  uint32_t format_major = 1;
  // gtest would otherwise print the struct's bytes, padding included.
  friend void PrintTo(const RoundTripCase& c, std::ostream* os) {
    *os << encoding_name(c.encoding) << (c.all_float ? " --float" : "") << " format "
        << c.format_major;
  }
};

class ExrRoundTrip : public ::testing::TestWithParam<RoundTripCase> {};

TEST_P(ExrRoundTrip, ReproducesTheAssetByteForByte) {
  const RoundTripCase c = GetParam();
  const fs::path dir =
      test::scratch_dir(std::string("exr-roundtrip-") + encoding_name(c.encoding) +
                        (c.all_float ? "-float" : "") + "-v" + std::to_string(c.format_major));
  const std::string asset = write_asset(dir, "a.pcso", c.encoding, c.format_major);
  ExrExportOptions options;
  options.all_float = c.all_float;
  const ExrExportReport report = export_exr_file(asset, (dir / "a.exr").string(), options);
  EXPECT_EQ(report.parts, kPlanes * kLevels);
  EXPECT_EQ(report.bytes, fs::file_size(dir / "a.exr"));
  const uint64_t bytes = import_exr_file((dir / "a.exr").string(), (dir / "b.pcso").string());

  const std::vector<uint8_t> original = read_file(asset);
  const std::vector<uint8_t> back = read_file((dir / "b.pcso").string());
  EXPECT_EQ(bytes, back.size());
  // Half and float texels travel exactly; unorm8 (through HALF) and unorm16 (through FLOAT)
  // re-quantize to the same integers, so the whole file comes back, checksums included.
  ASSERT_EQ(original.size(), back.size());
  EXPECT_TRUE(original == back) << "the re-imported asset differs from the original";

  const AssetPtr a = open_asset(asset), b = open_asset((dir / "b.pcso").string());
  for (uint32_t p = 0; p < kPlanes; ++p) {
    for (uint32_t l = 0; l < kLevels; ++l) {
      imp_level_info la, lb;
      ASSERT_EQ(imp_asset_get_level(a.get(), p, l, &la), IMP_OK);
      ASSERT_EQ(imp_asset_get_level(b.get(), p, l, &lb), IMP_OK);
      ASSERT_EQ(la.width, lb.width);
      ASSERT_EQ(la.height, lb.height);
      for (uint32_t y = 0; y < la.height; ++y) {
        for (uint32_t x = 0; x < la.width; ++x) {
          ASSERT_EQ(imp_level_texel(a.get(), p, l, x, y), imp_level_texel(b.get(), p, l, x, y))
              << "plane " << p << " level " << l << " texel " << x << "," << y;
        }
      }
    }
  }
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Encodings, ExrRoundTrip,
                         ::testing::Values(RoundTripCase{PCSO_ENCODING_UNORM8, false},
                                           RoundTripCase{PCSO_ENCODING_UNORM16, false},
                                           RoundTripCase{PCSO_ENCODING_HALF, false},
                                           RoundTripCase{PCSO_ENCODING_FLOAT, false},
                                           RoundTripCase{PCSO_ENCODING_UNORM8, true},
                                           RoundTripCase{PCSO_ENCODING_UNORM16, true},
                                           RoundTripCase{PCSO_ENCODING_UNORM8, false, 2},
                                           RoundTripCase{PCSO_ENCODING_HALF, false, 2},
                                           RoundTripCase{PCSO_ENCODING_UNORM16, true, 2}),
                         [](const ::testing::TestParamInfo<RoundTripCase>& param_info) {
                           return std::string(encoding_name(param_info.param.encoding)) +
                                  (param_info.param.all_float ? "_float" : "") + "_v" +
                                  std::to_string(param_info.param.format_major);
                         });

// A 2.0 tree: parts nodeNNN.planePP.levelL for the levels each node stores, the node's record
// as typed attributes on each of its parts, and the same bytes back.
TEST(ExrTree, NodesTravelAsPartsAndAttributes) {
  const fs::path dir = test::scratch_dir("exr-tree");
  const std::string asset = (dir / "tree.pcso").string(), exr = (dir / "tree.exr").string();
  const BakedImpostor tree = test::two_sphere_tree(4, 16, 5, PCSO_ENCODING_UNORM8);
  write_file_atomic(asset, serialize_pcso(tree));
  const ExrExportReport report = export_exr_file(asset, exr);
  EXPECT_EQ(report.parts, 4u * (3 + 5 + 5));  // the root stores levels [2, 5)

  Imf::MultiPartInputFile file(exr.c_str());
  ASSERT_EQ(file.parts(), int(report.parts));
  EXPECT_EQ(file.header(0).name(), "node000.plane00.level2");
  EXPECT_EQ(exr_part_name(7, 3, 2), "node007.plane03.level2");
  EXPECT_EQ(file.header(0).typedAttribute<Imf::IntAttribute>("pcso/nodeCount").value(), 3);
  int index = 0;
  for (uint32_t n = 0; n < 3; ++n) {
    const pcso::BakedNode& node = tree.nodes[n];
    for (uint32_t p = 0; p < 4; ++p) {
      for (uint32_t l = node.level_begin; l < 5; ++l, ++index) {
        const Imf::Header& h = file.header(index);
        EXPECT_EQ(h.name(), exr_part_name(n, p, l));
        EXPECT_EQ(h.typedAttribute<Imf::IntAttribute>("pcso/node").value(), int(n));
        EXPECT_EQ(h.typedAttribute<Imf::IntAttribute>("pcso/level").value(), int(l));
        EXPECT_EQ(h.typedAttribute<Imf::IntAttribute>("pcso/nodeLevelBegin").value(),
                  int(node.level_begin));
        EXPECT_EQ(h.typedAttribute<Imf::IntAttribute>("pcso/nodeLevelEnd").value(), 5);
        EXPECT_EQ(h.typedAttribute<Imf::IntAttribute>("pcso/nodeChildCount").value(),
                  int(node.child_count));
        EXPECT_EQ(h.typedAttribute<Imf::FloatAttribute>("pcso/nodeCutoverRadius").value(),
                  float(node.cutover_radius));
        EXPECT_EQ(h.typedAttribute<Imf::V3fAttribute>("pcso/nodeCenter").value().x,
                  float(node.center.x));
        EXPECT_EQ(h.typedAttribute<Imf::StringAttribute>("pcso/nodeTriangleCount").value(),
                  std::to_string(node.triangle_count));
        EXPECT_EQ(h.typedAttribute<Imf::FloatAttribute>("pcso/coveredArea").value(),
                  float(node.planes[p].covered_area));
      }
    }
  }
  import_exr_file(exr, (dir / "back.pcso").string());
  EXPECT_TRUE(read_file(asset) == read_file((dir / "back.pcso").string()))
      << "the re-imported tree differs from the original";

  // An edited export: a level of a leaf goes missing, a node's record disagrees.
  std::vector<Part> parts = read_parts(exr);
  parts.erase(parts.begin() + 3 * 4 + 1);  // node 1, plane 0, level 1
  write_parts((dir / "missing.exr").string(), parts);
  EXPECT_TRUE(
      contains(exr_error((dir / "missing.exr").string()), "part node001.plane00.level1 is missing"))
      << exr_error((dir / "missing.exr").string());
  parts = read_parts(exr);
  parts[3 * 4].header.insert("pcso/nodeLevelEnd", Imf::IntAttribute(6));
  write_parts((dir / "range.exr").string(), parts);
  EXPECT_TRUE(contains(exr_error((dir / "range.exr").string()),
                       "attribute pcso/nodeLevelEnd = 6 is outside [1, 5]"))
      << exr_error((dir / "range.exr").string());
  parts = read_parts(exr);
  for (Part& part : parts) {  // on every part of node 1, so that its copies agree
    if (part.header.name().rfind("node001.", 0) == 0) {
      part.header.insert("pcso/nodeChildCount", Imf::IntAttribute(5));
    }
  }
  write_parts((dir / "children.exr").string(), parts);
  EXPECT_TRUE(contains(exr_error((dir / "children.exr").string()), "must come after it"))
      << exr_error((dir / "children.exr").string());
  // Every part carries its node's record, and every copy is read: one that disagrees with the
  // node's first part (in name order) is refused, naming both parts.
  parts = read_parts(exr);
  find_part(parts, "node002.plane03.level4")
      .header.insert("pcso/nodeCutoverRadius", Imf::FloatAttribute(0.5f));
  write_parts((dir / "cutover.exr").string(), parts);
  EXPECT_TRUE(contains(exr_error((dir / "cutover.exr").string()),
                       "part node002.plane03.level4: attribute pcso/nodeCutoverRadius differs "
                       "from node002.plane00.level0's: a node's attributes must be the same on "
                       "all its parts"))
      << exr_error((dir / "cutover.exr").string());
  parts = read_parts(exr);
  find_part(parts, "node001.plane01.level0")
      .header.insert("pcso/nodeTriangleCount", Imf::StringAttribute("7"));
  write_parts((dir / "triangles.exr").string(), parts);
  EXPECT_TRUE(contains(exr_error((dir / "triangles.exr").string()),
                       "part node001.plane01.level0: attribute pcso/nodeTriangleCount differs"))
      << exr_error((dir / "triangles.exr").string());
  parts = read_parts(exr);
  find_part(parts, "node000.plane02.level3")
      .header.insert("pcso/nodeBboxMax", Imf::V3fAttribute(Imath::V3f(9, 9, 9)));
  write_parts((dir / "box.exr").string(), parts);
  EXPECT_TRUE(contains(exr_error((dir / "box.exr").string()),
                       "part node000.plane02.level3: attribute pcso/nodeBboxMax differs from "
                       "node000.plane00.level2's"))
      << exr_error((dir / "box.exr").string());
  fs::remove_all(dir);
}

TEST_F(ExrTest, AnEditedTexelIsQuantizedWithTheLevelsEncoding) {
  const std::string edited = craft("edited.exr", [](std::vector<Part>& parts) {
    Part& p = find_part(parts, "plane01.level2");
    p.pixels[3] = 0.3f;
    p.pixels[4] = 1.0f;
  });
  const std::string out = (dir_ / "edited.pcso").string();
  import_exr_file(edited, out);
  const AssetPtr a = open_asset(out);
  imp_level_info level;
  ASSERT_EQ(imp_asset_get_level(a.get(), 1, 2, &level), IMP_OK);
  // unorm8: within half a quantization step, and exactly the byte encode_texels gives.
  EXPECT_NEAR(imp_level_texel(a.get(), 1, 2, 3, 0), 0.3f, 0.5f / 255.0f);
  EXPECT_FLOAT_EQ(imp_level_texel(a.get(), 1, 2, 3, 0), 77.0f / 255.0f);
  EXPECT_EQ(imp_level_texel(a.get(), 1, 2, 4, 0), 1.0f);
  char err[256];
  EXPECT_EQ(imp_asset_verify_payloads(a.get(), err, sizeof err), IMP_OK) << err;
}

TEST_F(ExrTest, AnEXRResavedWithEveryChannelAsFloatStillImportsExactly) {
  // write_parts turns every channel into FLOAT and drops OpenEXR's chunkCount: what another
  // tool re-saving the file might do.
  const std::string resaved = craft("resaved.exr", [](std::vector<Part>&) {});
  const std::string out = (dir_ / "resaved.pcso").string();
  import_exr_file(resaved, out);
  EXPECT_TRUE(read_file(out) == read_file(asset_));
}

// ---- the layout, as OpenEXR reads it ----------------------------------------------------------

TEST_F(ExrTest, PartsAreNamedPerPlaneAndLevelWithTypedAttributes) {
  const AssetPtr asset = open_asset(asset_);
  imp_asset_info info;
  ASSERT_EQ(imp_asset_get_info(asset.get(), &info), IMP_OK);

  Imf::MultiPartInputFile file(exr_.c_str());
  ASSERT_EQ(file.parts(), int(kPlanes * kLevels));
  for (uint32_t p = 0; p < kPlanes; ++p) {
    imp_plane_info plane;
    ASSERT_EQ(imp_asset_get_plane(asset.get(), p, &plane), IMP_OK);
    for (uint32_t l = 0; l < kLevels; ++l) {
      const int index = int(p * kLevels + l);
      const Imf::Header& h = file.header(index);
      char name[32];
      std::snprintf(name, sizeof name, "plane%02u.level%u", p, l);
      ASSERT_TRUE(h.hasName());
      EXPECT_EQ(h.name(), name);
      EXPECT_EQ(exr_part_name(p, l), name);
      EXPECT_EQ(h.compression(), Imf::ZIP_COMPRESSION);

      imp_level_info level;
      ASSERT_EQ(imp_asset_get_level(asset.get(), p, l, &level), IMP_OK);
      EXPECT_EQ(h.dataWindow().min, Imath::V2i(0, 0));
      EXPECT_EQ(h.dataWindow().max, Imath::V2i(int(level.width) - 1, int(level.height) - 1));
      const Imf::Channel* y = h.channels().findChannel("Y");
      ASSERT_NE(y, nullptr);
      EXPECT_EQ(y->type, Imf::HALF);  // unorm8
      int channels = 0;
      for (auto it = h.channels().begin(); it != h.channels().end(); ++it) ++channels;
      EXPECT_EQ(channels, 1);

      const auto* ip = h.findTypedAttribute<Imf::IntAttribute>("pcso/plane");
      const auto* il = h.findTypedAttribute<Imf::IntAttribute>("pcso/level");
      ASSERT_NE(ip, nullptr);
      ASSERT_NE(il, nullptr);
      EXPECT_EQ(ip->value(), int(p));
      EXPECT_EQ(il->value(), int(l));
      const auto* normal = h.findTypedAttribute<Imf::V3fAttribute>("pcso/normal");
      ASSERT_NE(normal, nullptr);
      EXPECT_EQ(normal->value(), Imath::V3f(plane.normal[0], plane.normal[1], plane.normal[2]));
      ASSERT_NE(h.findTypedAttribute<Imf::V3fAttribute>("pcso/axisU"), nullptr);
      ASSERT_NE(h.findTypedAttribute<Imf::V3fAttribute>("pcso/axisV"), nullptr);
      const auto* origin = h.findTypedAttribute<Imf::V2fAttribute>("pcso/origin");
      ASSERT_NE(origin, nullptr);
      EXPECT_EQ(origin->value(), Imath::V2f(level.origin_u, level.origin_v));
      const auto* texel = h.findTypedAttribute<Imf::FloatAttribute>("pcso/texelSize");
      const auto* blur = h.findTypedAttribute<Imf::FloatAttribute>("pcso/blurRadius");
      const auto* sigma = h.findTypedAttribute<Imf::FloatAttribute>("pcso/sigma");
      const auto* area = h.findTypedAttribute<Imf::FloatAttribute>("pcso/coveredArea");
      ASSERT_TRUE(texel && blur && sigma && area);
      EXPECT_EQ(texel->value(), level.texel_size);
      EXPECT_EQ(blur->value(), level.blur_radius);
      EXPECT_EQ(sigma->value(), level.sigma);
      EXPECT_EQ(area->value(), plane.covered_area);
      const auto* encoding = h.findTypedAttribute<Imf::StringAttribute>("pcso/encoding");
      ASSERT_NE(encoding, nullptr);
      EXPECT_EQ(encoding->value(), "unorm8");
      // File-wide attributes on the first part only.
      EXPECT_EQ(h.findTypedAttribute<Imf::IntAttribute>("pcso/planeCount") != nullptr, index == 0);
    }
  }

  const Imf::Header& first = file.header(0);
  EXPECT_EQ(first.typedAttribute<Imf::IntAttribute>("pcso/planeCount").value(), int(kPlanes));
  EXPECT_EQ(first.typedAttribute<Imf::IntAttribute>("pcso/levelCount").value(), int(kLevels));
  EXPECT_EQ(first.typedAttribute<Imf::V2iAttribute>("pcso/formatVersion").value(),
            Imath::V2i(1, PCSO_VERSION_1_MINOR));  // the fixture's 1.x export
  EXPECT_EQ(first.typedAttribute<Imf::V3fAttribute>("pcso/bboxMin").value(),
            Imath::V3f(info.bbox_min[0], info.bbox_min[1], info.bbox_min[2]));
  EXPECT_EQ(first.typedAttribute<Imf::V3fAttribute>("pcso/bboxMax").value(),
            Imath::V3f(info.bbox_max[0], info.bbox_max[1], info.bbox_max[2]));
  EXPECT_EQ(first.typedAttribute<Imf::V3fAttribute>("pcso/center").value(),
            Imath::V3f(info.center[0], info.center[1], info.center[2]));
  EXPECT_EQ(first.typedAttribute<Imf::StringAttribute>("pcso/kernelRule").value(), "gauss_pow2");
  EXPECT_EQ(first.typedAttribute<Imf::FloatAttribute>("pcso/sigmaScale").value(), info.sigma_scale);
  EXPECT_EQ(first.typedAttribute<Imf::FloatAttribute>("pcso/coveringSimilarity").value(),
            info.covering_similarity);
  EXPECT_EQ(first.typedAttribute<Imf::StringAttribute>("pcso/sourceName").value(), "two-boxes.obj");
  EXPECT_EQ(first.typedAttribute<Imf::StringAttribute>("pcso/sourceHash").value(),
            "0123456789abcdef");
  EXPECT_EQ(first.typedAttribute<Imf::StringAttribute>("pcso/triangleCount").value(), "24");
  EXPECT_EQ(first.typedAttribute<Imf::IntAttribute>("pcso/settingResolution").value(), 24);
  EXPECT_EQ(first.typedAttribute<Imf::StringAttribute>("pcso/settingEncoding").value(), "unorm8");
  EXPECT_EQ(first.typedAttribute<Imf::StringAttribute>("pcso/toolVersion").value(),
            std::string("pcso ") + PCSO_VERSION_STRING);
}

TEST_F(ExrTest, PixelsAreTheDecodedTexelsRowZeroFirst) {
  const AssetPtr asset = open_asset(asset_);
  const std::vector<Part> parts = read_parts(exr_);
  for (uint32_t p = 0; p < kPlanes; ++p) {
    for (uint32_t l = 0; l < kLevels; ++l) {
      const Part& part = parts[p * kLevels + l];
      for (int y = 0; y < part.height; ++y) {
        for (int x = 0; x < part.width; ++x) {
          const float texel = imp_level_texel(asset.get(), p, l, uint32_t(x), uint32_t(y));
          // HALF holds q / 255 to within 2^-11 relative.
          ASSERT_NEAR(part.pixels[size_t(y) * part.width + x], texel, 1e-3f * texel + 1e-7f);
        }
      }
    }
  }
  float sum = 0;
  for (float v : parts[0].pixels) sum += v;
  EXPECT_GT(sum, 1.0f);  // a real silhouette, not an empty image
}

TEST_F(ExrTest, ABc4AssetExportsItsDecodedBlocksAndReimportsToTheSameTexels) {
  const std::string bc4 = write_asset(dir_, "bc4.pcso", PCSO_ENCODING_BC4, 2);  // 2.0 only
  const std::string exr = (dir_ / "bc4.exr").string();
  export_exr_file(bc4, exr);
  import_exr_file(exr, (dir_ / "back.pcso").string());
  const AssetPtr asset = open_asset(bc4), back = open_asset((dir_ / "back.pcso").string());
  const std::vector<Part> parts = read_parts(exr);
  for (uint32_t p = 0; p < kPlanes; ++p) {
    for (uint32_t l = 0; l < kLevels; ++l) {
      const Part& part = parts[p * kLevels + l];
      EXPECT_EQ(part.header.channels().findChannel("Y")->type, Imf::HALF);
      for (int y = 0; y < part.height; ++y) {
        for (int x = 0; x < part.width; ++x) {
          const float texel = imp_level_texel(asset.get(), p, l, uint32_t(x), uint32_t(y));
          ASSERT_NEAR(part.pixels[size_t(y) * part.width + x], texel, 1e-3f * texel + 1e-7f);
          // The decoded values are BC4 palette values: re-encoding them finds a block of
          // zero error, so the texels would come back even without the kept blocks.
          ASSERT_EQ(imp_level_texel(back.get(), p, l, uint32_t(x), uint32_t(y)), texel)
              << "plane " << p << " level " << l << " texel " << x << "," << y;
        }
      }
    }
  }
  // The exported blocks (pcso/bc4Payload) are written back: the same bytes.
  EXPECT_TRUE(read_file(bc4) == read_file((dir_ / "back.pcso").string()));
}

TEST_F(ExrTest, ChannelTypeFollowsTheEncodingRuleAndCompressionIsSelectable) {
  const std::string u16 = write_asset(dir_, "u16.pcso", PCSO_ENCODING_UNORM16);
  const std::string half = write_asset(dir_, "half.pcso", PCSO_ENCODING_HALF);
  ExrExportOptions piz;
  ASSERT_TRUE(exr_compression_from_name("piz", &piz.compression));
  export_exr_file(u16, (dir_ / "u16.exr").string(), piz);
  export_exr_file(half, (dir_ / "half.exr").string());
  ExrExportOptions all_float;
  all_float.all_float = true;
  ASSERT_TRUE(exr_compression_from_name("none", &all_float.compression));
  export_exr_file(asset_, (dir_ / "float.exr").string(), all_float);
  ExrCompression ignored;
  EXPECT_FALSE(exr_compression_from_name("b44", &ignored));

  auto check = [](const fs::path& path, Imf::PixelType type, Imf::Compression compression) {
    Imf::MultiPartInputFile file(path.c_str());
    for (int i = 0; i < file.parts(); ++i) {
      EXPECT_EQ(file.header(i).channels().findChannel("Y")->type, type) << path;
      EXPECT_EQ(file.header(i).compression(), compression) << path;
    }
  };
  check(dir_ / "u16.exr", Imf::FLOAT, Imf::PIZ_COMPRESSION);
  check(dir_ / "half.exr", Imf::HALF, Imf::ZIP_COMPRESSION);
  check(dir_ / "float.exr", Imf::FLOAT, Imf::NO_COMPRESSION);
}

// ---- refusals ---------------------------------------------------------------------------

TEST_F(ExrTest, RefusesAMissingPart) {
  const std::string bad = craft("missing.exr", [](std::vector<Part>& parts) {
    parts.erase(parts.begin() + 1 * kLevels + 2);  // plane01.level2
  });
  const std::string e = exr_error(bad);
  EXPECT_TRUE(contains(e, "missing.exr")) << e;
  EXPECT_TRUE(contains(e, "part plane01.level2 is missing")) << e;
}

TEST_F(ExrTest, RefusesAnUnexpectedPart) {
  const std::string bad = craft("extra.exr", [](std::vector<Part>& parts) {
    Part extra = parts.back();
    extra.header.setName("plane09.level0");
    parts.push_back(extra);
  });
  const std::string e = exr_error(bad);
  EXPECT_TRUE(contains(e, "unexpected part plane09.level0")) << e;
}

TEST_F(ExrTest, RefusesAnAttributeOfTheWrongType) {
  const std::string bad = craft("wrong-type.exr", [](std::vector<Part>& parts) {
    Imf::Header& h = find_part(parts, "plane02.level0").header;
    erase_attribute(h, "pcso/normal");  // insert() refuses to change an attribute's type
    h.insert("pcso/normal", Imf::StringAttribute("up"));
  });
  const std::string e = exr_error(bad);
  EXPECT_TRUE(contains(e,
                       "wrong-type.exr: part plane02.level0: attribute pcso/normal has type "
                       "string, expected v3f"))
      << e;

  const std::string bad_count = craft("wrong-count.exr", [](std::vector<Part>& parts) {
    Imf::Header& h = find_part(parts, "plane00.level0").header;
    erase_attribute(h, "pcso/planeCount");
    h.insert("pcso/planeCount", Imf::FloatAttribute(4));
  });
  const std::string e2 = exr_error(bad_count);
  EXPECT_TRUE(contains(e2, "attribute pcso/planeCount has type float, expected int")) << e2;
}

TEST_F(ExrTest, RefusesPlaneAttributesThatDisagreeBetweenLevels) {
  const std::string bad = craft("tilted.exr", [](std::vector<Part>& parts) {
    find_part(parts, "plane02.level3")
        .header.typedAttribute<Imf::V3fAttribute>("pcso/axisU")
        .value()
        .x += 0.01f;
  });
  const std::string e = exr_error(bad);
  EXPECT_TRUE(
      contains(e, "part plane02.level3: attribute pcso/axisU differs from plane02.level0's"))
      << e;
}

TEST_F(ExrTest, RefusesAMissingAttribute) {
  const std::string bad = craft("no-texel-size.exr", [](std::vector<Part>& parts) {
    erase_attribute(find_part(parts, "plane03.level4").header, "pcso/texelSize");
  });
  const std::string e = exr_error(bad);
  EXPECT_TRUE(contains(e, "part plane03.level4: attribute pcso/texelSize is missing")) << e;
}

TEST_F(ExrTest, RefusesSizesThatBreakTheKernelRule) {
  const std::string bad = craft("wide.exr", [](std::vector<Part>& parts) {
    Part& p = find_part(parts, "plane01.level3");
    std::vector<float> wider;
    for (int y = 0; y < p.height; ++y) {
      wider.insert(wider.end(), p.pixels.begin() + y * p.width,
                   p.pixels.begin() + (y + 1) * p.width);
      wider.push_back(0.0f);
    }
    p.pixels = wider;
    p.width += 1;
  });
  const std::string e = exr_error(bad);
  EXPECT_TRUE(contains(e, "part plane01.level3: data window is")) << e;
  EXPECT_TRUE(contains(e, "kernel rule")) << e;
}

TEST_F(ExrTest, RefusesNonFiniteAndOutOfRangeTexels) {
  const std::string nan = craft("nan.exr", [](std::vector<Part>& parts) {
    find_part(parts, "plane02.level1").pixels[5] = std::numeric_limits<float>::quiet_NaN();
  });
  const std::string e = exr_error(nan);
  EXPECT_TRUE(contains(e, "part plane02.level1: texel (5, 0)")) << e;
  EXPECT_TRUE(contains(e, "not finite")) << e;

  const std::string big = craft("big.exr", [](std::vector<Part>& parts) {
    find_part(parts, "plane00.level0").pixels[0] = 1.5f;
  });
  const std::string e2 = exr_error(big);
  EXPECT_TRUE(contains(e2, "part plane00.level0: texel (0, 0) = 1.5")) << e2;
  EXPECT_TRUE(contains(e2, "outside [0, 1]")) << e2;
}

TEST_F(ExrTest, NeverCrashesOnABrokenFileAndLeavesTheTargetUntouched) {
  const std::vector<uint8_t> exr = read_file(exr_);
  const std::string target = (dir_ / "target.pcso").string();
  const std::vector<uint8_t> sentinel = {'o', 'l', 'd'};
  write_file_atomic(target, sentinel);
  // Garbage, a .pcso, and the EXR truncated at many lengths (header, offsets, pixels).
  std::vector<std::vector<uint8_t>> inputs = {{'n', 'o', 't', ' ', 'e', 'x', 'r'},
                                              read_file(asset_)};
  for (size_t cut : {size_t(0), size_t(4), size_t(100), size_t(1000), exr.size() / 3,
                     exr.size() / 2, exr.size() - 1}) {
    inputs.emplace_back(exr.begin(), exr.begin() + std::ptrdiff_t(cut));
  }
  for (size_t i = 0; i < inputs.size(); ++i) {
    const std::string path = (dir_ / ("broken" + std::to_string(i) + ".exr")).string();
    write_file_atomic(path, inputs[i]);
    try {
      import_exr_file(path, target);
      ADD_FAILURE() << "input " << i << " was accepted";
    } catch (const ExrError& e) {
      EXPECT_TRUE(contains(e.what(), path)) << e.what();
    }
    EXPECT_TRUE(read_file(target) == sentinel);
  }
  const std::string e = exr_error((dir_ / "does-not-exist.exr").string());
  EXPECT_TRUE(contains(e, "does-not-exist.exr")) << e;
}

TEST_F(ExrTest, RefusesAnAttributeSizePastTheEndBeforeAllocatingIt) {
  std::vector<uint8_t> bytes = read_file(exr_);
  const std::string key("pcso/axisU\0v3f\0", 15);  // name, type, then the size
  const auto it = std::search(bytes.begin(), bytes.end(), key.begin(), key.end());
  ASSERT_NE(it, bytes.end());
  const int32_t huge = 0x5a00000c;
  std::memcpy(&*(it + std::ptrdiff_t(key.size())), &huge, 4);
  const std::string path = (dir_ / "huge-attribute.exr").string();
  write_file_atomic(path, bytes);
  const std::string e = exr_error(path);
  EXPECT_TRUE(contains(e,
                       "huge-attribute.exr: not a valid OpenEXR file: attribute pcso/axisU of "
                       "part 0 declares 1509949452 bytes, past the end of the file"))
      << e;
}

// fuzz finding exr_import/chlist-size-desync.exr: OpenEXR reads a known type by its own
// rule, not by the size the file declares, so a declared size that disagrees with the type
// put OpenEXR's reading out of step with the pre-check, and a string size it then read from
// the middle of a value allocated 1.8 GB. Sizes must now agree with their types.
TEST_F(ExrTest, RefusesAnAttributeSizeThatDisagreesWithItsType) {
  auto with_size = [&](const std::string& name, const std::string& type, int32_t size) {
    std::vector<uint8_t> bytes = read_file(exr_);
    const std::string key = name + '\0' + type + '\0';
    const auto it = std::search(bytes.begin(), bytes.end(), key.begin(), key.end());
    EXPECT_NE(it, bytes.end()) << name;
    if (it == bytes.end()) return std::string();
    std::memcpy(&*(it + std::ptrdiff_t(key.size())), &size, 4);
    const std::string path = (dir_ / (type + "-size.exr")).string();
    write_file_atomic(path, bytes);
    return exr_error(path);
  };
  const std::string v3f = with_size("pcso/axisU", "v3f", 16);
  EXPECT_TRUE(contains(v3f,
                       "v3f-size.exr: not a valid OpenEXR file: attribute pcso/axisU of "
                       "part 0 (v3f) declares 16 bytes, but a v3f has 12"))
      << v3f;
  const std::string chlist = with_size("channels", "chlist", 18);
  EXPECT_TRUE(contains(chlist,
                       "chlist-size.exr: not a valid OpenEXR file: attribute channels "
                       "of part 0 (chlist) declares 18 bytes, but its channel list"))
      << chlist;
}

// A small file whose data window claims 2^28 texels is refused before they are allocated:
// no lossless EXR compression packs more than about 520 texels into a byte.
TEST_F(ExrTest, RefusesMoreTexelsThanTheFileCanHold) {
  std::vector<uint8_t> bytes = read_file(exr_);
  ASSERT_LT(bytes.size() * 1024, size_t(1) << 28);
  const std::string key("dataWindow\0box2i\0", 17);
  const auto it = std::search(bytes.begin(), bytes.end(), key.begin(), key.end());
  ASSERT_NE(it, bytes.end());
  const int32_t window[4] = {0, 0, 16383, 16383};  // the first part's: plane00.level0
  std::memcpy(&*(it + std::ptrdiff_t(key.size() + 4)), window, sizeof window);
  const std::string path = (dir_ / "bomb.exr").string();
  write_file_atomic(path, bytes);
  const std::string e = exr_error(path);
  EXPECT_TRUE(contains(e, "bomb.exr: the parts declare at least 268435456 texels in a file of"))
      << e;
  EXPECT_TRUE(contains(e, "more than 1024 per byte")) << e;
}

TEST_F(ExrTest, SurvivesCorruptedBytesAnywhereInTheFile) {
  const std::vector<uint8_t> exr = read_file(exr_);
  const std::string path = (dir_ / "flipped.exr").string();
  int refused = 0, accepted = 0;
  // Every byte of the headers and offset tables is hit at some stride, then the pixel data.
  for (size_t at = 0; at < exr.size(); at += at < 8192 ? 7 : 997) {
    std::vector<uint8_t> bytes = exr;
    bytes[at] ^= static_cast<uint8_t>(0x5a);
    std::ofstream(path, std::ios::binary | std::ios::trunc)
        .write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    try {
      const std::vector<uint8_t> pcso = pcso_from_exr(path);
      ++accepted;  // e.g. a changed pixel that is still in [0, 1]: a valid edit
      imp_asset* a = nullptr;
      imp_open_options options = imp_open_options_default();
      options.flags |= IMP_OPEN_VERIFY_PAYLOADS;
      EXPECT_EQ(imp_asset_open_memory(pcso.data(), pcso.size(), &options, &a, nullptr, 0), IMP_OK);
      imp_asset_close(a);
    } catch (const ExrError& err) {
      ++refused;
      EXPECT_TRUE(contains(err.what(), path)) << err.what();
    }
  }
  EXPECT_GT(refused, 0);
  SUCCEED() << refused << " refused, " << accepted << " accepted";
}

// ---- verify -----------------------------------------------------------------------------

TEST_F(ExrTest, VerifyCatchesAFlippedPayloadBitAndATruncatedFile) {
  EXPECT_TRUE(verify_asset(asset_).ok) << verify_asset(asset_).reason;
  EXPECT_EQ(verify_asset(asset_).line(), "OK " + asset_);

  std::vector<uint8_t> bytes = read_file(asset_);
  pcso_file_header header;
  std::memcpy(&header, bytes.data(), sizeof header);
  std::vector<uint8_t> flipped = bytes;
  flipped[header.payload_offset + 7] ^= 0x04;  // in plane 0 level 0's payload
  const std::string bit = (dir_ / "bit.pcso").string();
  write_file_atomic(bit, flipped);
  const VerifyResult r = verify_asset(bit);
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(contains(r.reason, "checksum")) << r.reason;
  EXPECT_EQ(r.result, IMP_ERROR_CHECKSUM);
  EXPECT_TRUE(contains(r.line(), "FAIL " + bit + ": ")) << r.line();

  const std::string cut = (dir_ / "cut.pcso").string();
  write_file_atomic(cut, bytes.data(), bytes.size() - 100);
  const VerifyResult t = verify_asset(cut);
  EXPECT_FALSE(t.ok);
  EXPECT_TRUE(contains(t.reason, "truncated")) << t.reason;
  EXPECT_EQ(t.result, IMP_ERROR_TRUNCATED);

  std::vector<uint8_t> records = bytes;
  records[offsetof(pcso_file_header, plane_count)] ^= 0x01;  // caught by the records checksum
  const std::string rec = (dir_ / "records.pcso").string();
  write_file_atomic(rec, records);
  EXPECT_FALSE(verify_asset(rec).ok);
}

TEST_F(ExrTest, VerifyWalksDirectoriesInOrderAndReportsEmptyOnes) {
  const fs::path lib = dir_ / "library";
  fs::create_directories(lib / "sub");
  fs::create_directories(dir_ / "empty");
  fs::copy_file(asset_, lib / "b.pcso");
  fs::copy_file(asset_, lib / "sub" / "a.pcso");
  write_file_atomic((lib / "notes.txt").string(), std::vector<uint8_t>{'x'});
  const std::vector<AssetEntry> entries =
      collect_assets({lib.string(), (dir_ / "empty").string(), (dir_ / "nope.pcso").string()});
  ASSERT_EQ(entries.size(), 4u);
  EXPECT_EQ(entries[0].path, (lib / "b.pcso").string());
  EXPECT_EQ(entries[1].path, (lib / "sub" / "a.pcso").string());
  EXPECT_TRUE(entries[0].problem.empty() && entries[1].problem.empty());
  EXPECT_TRUE(contains(entries[2].problem, "no .pcso files")) << entries[2].problem;
  EXPECT_TRUE(contains(entries[3].problem, "no such file")) << entries[3].problem;
}

// ---- contact sheets ---------------------------------------------------------------------

std::array<uint32_t, 2> png_size(const std::string& path) {
  const std::vector<uint8_t> b = read_file(path);
  EXPECT_GE(b.size(), 24u);
  EXPECT_EQ(std::memcmp(b.data(), "\x89PNG\r\n\x1a\n", 8), 0);
  auto be32 = [&](size_t o) {
    return uint32_t(b[o]) << 24 | uint32_t(b[o + 1]) << 16 | uint32_t(b[o + 2]) << 8 | b[o + 3];
  };
  return {be32(16), be32(20)};
}

TEST_F(ExrTest, ContactSheetTilesEveryPlaneAndLevel) {
  const AssetPtr asset = open_asset(asset_);
  ContactSheetOptions options;
  options.cell_size = 32;
  const std::string png = (dir_ / "sheet.png").string();
  const ContactSheetReport r = write_contact_sheet(asset.get(), png, options);
  EXPECT_EQ(png_size(png), (std::array<uint32_t, 2>{r.width, r.height}));
  EXPECT_GT(r.width, kLevels * 32u);
  EXPECT_GT(r.height, kPlanes * 32u);

  // No font: tick marks, and the sheet is still written.
  options.font = (dir_ / "no-such-font.ttf").string();
  const std::string ticks = (dir_ / "ticks.png").string();
  const ContactSheetReport t = write_contact_sheet(asset.get(), ticks, options);
  EXPECT_FALSE(t.text_labels);
  EXPECT_FALSE(t.font_note.empty());
  EXPECT_EQ(png_size(ticks), (std::array<uint32_t, 2>{t.width, t.height}));
}

// ---- the depth channel (format 2.2) -------------------------------------------------------

// A bake of the test mesh with the depth channel: levels 3 and 4 have one. `leaf_triangles`
// splits it into a tree.
std::string write_depth_asset(const fs::path& dir, const std::string& name, uint32_t encoding,
                              uint32_t leaf_triangles = 0) {
  BakeSettings s = small_settings(encoding, 2);
  s.depth = true;
  s.leaf_triangles = leaf_triangles;
  const std::string path = (dir / name).string();
  write_file_atomic(path, bake_impostor(test_mesh(), s));
  return path;
}

// Calls f(node, plane, level, coverage info, depth info) for every level with depth.
void for_each_depth_level(
    const imp_asset* a,
    const std::function<void(uint32_t, uint32_t, uint32_t, const imp_level_info&,
                             const imp_depth_info&)>& f) {
  for (uint32_t n = 0; n < imp_asset_node_count(a); ++n) {
    imp_node_info node{};
    node.struct_size = sizeof node;
    ASSERT_EQ(imp_asset_get_node(a, n, &node), IMP_OK);
    for (uint32_t p = 0; p < kPlanes; ++p) {
      for (uint32_t l = node.level_begin; l < node.level_end; ++l) {
        imp_level_info level;
        imp_depth_info depth;
        ASSERT_EQ(imp_node_get_level(a, n, p, l, &level), IMP_OK);
        if (imp_node_get_depth(a, n, p, l, &depth) == IMP_OK) f(n, p, l, level, depth);
      }
    }
  }
}

std::vector<float> decode_rows(const imp_asset* a, uint32_t n, uint32_t p, uint32_t l,
                               const imp_level_info& level, bool depth) {
  std::vector<float> texels(size_t(level.width) * level.height);
  for (uint32_t y = 0; y < level.height; ++y) {
    float* row = texels.data() + size_t(y) * level.width;
    EXPECT_EQ(depth ? imp_node_depth_decode_row(a, n, p, l, y, row)
                    : imp_node_level_decode_row(a, n, p, l, y, row),
              IMP_OK);
  }
  return texels;
}

// Every coverage and depth texel and every depth range of `a` and `b` are the same, and they
// have depth on the same levels.
void expect_same_texels(const imp_asset* a, const imp_asset* b) {
  uint32_t levels = 0;
  for_each_depth_level(a, [&](uint32_t n, uint32_t p, uint32_t l, const imp_level_info& la,
                              const imp_depth_info& da) {
    ++levels;
    imp_level_info lb;
    imp_depth_info db;
    ASSERT_EQ(imp_node_get_level(b, n, p, l, &lb), IMP_OK);
    ASSERT_EQ(imp_node_get_depth(b, n, p, l, &db), IMP_OK) << n << " " << p << " " << l;
    EXPECT_EQ(da.depth_range, db.depth_range);
    ASSERT_EQ(la.width, lb.width);
    ASSERT_EQ(la.height, lb.height);
    for (const bool depth : {false, true}) {
      EXPECT_TRUE(decode_rows(a, n, p, l, la, depth) == decode_rows(b, n, p, l, lb, depth))
          << "node " << n << " plane " << p << " level " << l << (depth ? " depth" : "");
    }
  });
  uint32_t levels_b = 0;
  for_each_depth_level(b, [&](uint32_t, uint32_t, uint32_t, const imp_level_info&,
                              const imp_depth_info&) { ++levels_b; });
  EXPECT_GT(levels, 0u);
  EXPECT_EQ(levels, levels_b);
}

struct DepthCase {
  uint32_t encoding;
  uint32_t leaf_triangles;
  bool all_float;
  friend void PrintTo(const DepthCase& c, std::ostream* os) {
    *os << encoding_name(c.encoding) << " leaf-triangles " << c.leaf_triangles
        << (c.all_float ? " --float" : "");
  }
};

class ExrDepthRoundTrip : public ::testing::TestWithParam<DepthCase> {};

// Each level with depth gets a part NAME.depth right after its coverage part NAME, and the
// import gives back the file byte for byte (BC4 through the kept blocks, pcso/bc4Payload).
TEST_P(ExrDepthRoundTrip, ReproducesTheAssetWithItsDepthChannel) {
  const DepthCase c = GetParam();
  const fs::path dir =
      test::scratch_dir(std::string("exr-depth-") + encoding_name(c.encoding) + "-" +
                        std::to_string(c.leaf_triangles) + (c.all_float ? "-float" : ""));
  const std::string asset = write_depth_asset(dir, "a.pcso", c.encoding, c.leaf_triangles);
  const std::string exr = (dir / "a.exr").string(), back = (dir / "b.pcso").string();
  ExrExportOptions options;
  options.all_float = c.all_float;
  const ExrExportReport report = export_exr_file(asset, exr, options);
  const AssetPtr a = open_asset(asset);
  if (c.leaf_triangles != 0) {
    ASSERT_GT(imp_asset_node_count(a.get()), 1u);
  }

  // The parts in file order: each coverage part, then its depth part where it has one.
  const std::vector<Part> parts = read_parts(exr);
  ASSERT_EQ(parts.size(), report.parts);
  size_t i = 0, depth_parts = 0;
  for (uint32_t n = 0; n < imp_asset_node_count(a.get()); ++n) {
    imp_node_info node{};
    node.struct_size = sizeof node;
    ASSERT_EQ(imp_asset_get_node(a.get(), n, &node), IMP_OK);
    for (uint32_t p = 0; p < kPlanes; ++p) {
      for (uint32_t l = node.level_begin; l < node.level_end; ++l) {
        ASSERT_LT(i, parts.size());
        EXPECT_EQ(parts[i++].header.name(), exr_part_name(n, p, l));
        if (l < 3) continue;
        ASSERT_LT(i, parts.size());
        EXPECT_EQ(parts[i++].header.name(), exr_part_name(n, p, l) + ".depth");
        ++depth_parts;
      }
    }
  }
  EXPECT_EQ(i, parts.size());
  EXPECT_GT(depth_parts, 0u);
  EXPECT_EQ(parts[0].header.typedAttribute<Imf::IntAttribute>("pcso/depthLevelBegin").value(), 3);
  EXPECT_EQ(parts[0].header.typedAttribute<Imf::V2iAttribute>("pcso/formatVersion").value(),
            Imath::V2i(2, 2));

  import_exr_file(exr, back);
  const AssetPtr b = open_asset(back);
  expect_same_texels(a.get(), b.get());
  EXPECT_TRUE(read_file(asset) == read_file(back)) << "the re-imported asset differs";
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Encodings, ExrDepthRoundTrip,
                         ::testing::Values(DepthCase{PCSO_ENCODING_UNORM8, 0, false},
                                           DepthCase{PCSO_ENCODING_UNORM8, 8, false},
                                           DepthCase{PCSO_ENCODING_UNORM8, 8, true},
                                           DepthCase{PCSO_ENCODING_UNORM16, 0, false},
                                           DepthCase{PCSO_ENCODING_HALF, 8, false},
                                           DepthCase{PCSO_ENCODING_FLOAT, 0, false},
                                           DepthCase{PCSO_ENCODING_BC4, 0, false},
                                           DepthCase{PCSO_ENCODING_BC4, 8, false}),
                         [](const ::testing::TestParamInfo<DepthCase>& param_info) {
                           return std::string(encoding_name(param_info.param.encoding)) + "_" +
                                  std::to_string(param_info.param.leaf_triangles) +
                                  (param_info.param.all_float ? "_float" : "");
                         });

// A depth part holds the stored texels d as libimpostor decodes them (Y), the depth z they
// give as the query reads it (Z), and the depth record's fields as attributes.
TEST(ExrDepth, DepthPartsHoldTheDecodedTexelsTheirDepthAndTheRecord) {
  const fs::path dir = test::scratch_dir("exr-depth-values");
  const std::string asset = write_depth_asset(dir, "a.pcso", PCSO_ENCODING_UNORM8, 8);
  const std::string exr = (dir / "a.exr").string();
  export_exr_file(asset, exr);
  std::vector<Part> parts = read_parts(exr);
  const AssetPtr a = open_asset(asset);
  size_t moved = 0;
  for_each_depth_level(a.get(), [&](uint32_t n, uint32_t p, uint32_t l, const imp_level_info& level,
                                    const imp_depth_info& depth) {
    const Part& part = find_part(parts, exr_part_name(n, p, l) + ".depth");
    const Imf::Header& h = part.header;
    EXPECT_EQ(h.channels().findChannel("Y")->type, Imf::HALF);  // unorm8, as the coverage
    EXPECT_EQ(h.channels().findChannel("Z")->type, Imf::FLOAT);
    EXPECT_EQ(h.typedAttribute<Imf::IntAttribute>("pcso/node").value(), int(n));
    EXPECT_EQ(h.typedAttribute<Imf::IntAttribute>("pcso/plane").value(), int(p));
    EXPECT_EQ(h.typedAttribute<Imf::IntAttribute>("pcso/level").value(), int(l));
    EXPECT_EQ(h.typedAttribute<Imf::FloatAttribute>("pcso/depthRange").value(), depth.depth_range);
    char checksum[17];
    std::snprintf(checksum, sizeof checksum, "%016llx",
                  static_cast<unsigned long long>(depth.payload_checksum));
    EXPECT_EQ(h.typedAttribute<Imf::StringAttribute>("pcso/payloadChecksum").value(), checksum);
    ASSERT_EQ(part.width, int(level.width));
    ASSERT_EQ(part.height, int(level.height));
    const std::vector<float> d = decode_rows(a.get(), n, p, l, level, true);
    const std::vector<float> c = decode_rows(a.get(), n, p, l, level, false);
    const float hr = depth.depth_range;
    for (size_t i = 0; i < d.size(); ++i) {
      ASSERT_NEAR(part.pixels[i], d[i], 1e-3f * d[i]) << "texel " << i;  // d as half
      // z = h (2 d / c - 1) where covered (SPEC.md), within [-h, h]; 0 where not.
      const float want = c[i] > 0 ? std::clamp(hr * (2 * d[i] / c[i] - 1), -hr, hr) : 0.0f;
      ASSERT_NEAR(part.z[i], want, 1e-5f * hr) << "texel " << i << " d " << d[i] << " c " << c[i];
      ASSERT_LE(std::fabs(part.z[i]), hr);
      if (c[i] > 0.5f && std::fabs(part.z[i]) > 0.05f * hr) ++moved;
    }
  });
  EXPECT_GT(moved, 0u) << "no covered texel away from the node's centre";
  fs::remove_all(dir);
}

// The golden 2.2 file (a BC4 tree with depth) through export and import: the same bytes, so
// every texel of the coverage and of the depth channel, every depth range and the levels'
// mapping. The 2.1 golden BC4 tree, from an older encoder, comes back byte for byte too.
TEST(ExrDepth, TheGolden22FileTravelsThroughEXR) {
  const fs::path dir = test::scratch_dir("exr-depth-golden");
  const std::string golden =
      std::string(PCSO_SOURCE_DIR) + "/tests/golden/pcso-v2.2-tree-bc4-depth.pcso";
  const std::string exr = (dir / "golden.exr").string(), back = (dir / "back.pcso").string();
  export_exr_file(golden, exr);
  import_exr_file(exr, back);
  EXPECT_TRUE(read_file(golden) == read_file(back)) << "the re-imported golden file differs";
  const std::string golden21 =
      std::string(PCSO_SOURCE_DIR) + "/tests/golden/pcso-v2.1-tree-bc4.pcso";
  export_exr_file(golden21, (dir / "golden21.exr").string());
  EXPECT_TRUE(pcso_from_exr((dir / "golden21.exr").string()) == read_file(golden21));
  const AssetPtr a = open_asset(golden), b = open_asset(back);
  imp_asset_info ia, ib;
  ASSERT_EQ(imp_asset_get_info(a.get(), &ia), IMP_OK);
  ASSERT_EQ(imp_asset_get_info(b.get(), &ib), IMP_OK);
  EXPECT_EQ(ib.version_major, 2u);
  EXPECT_EQ(ib.version_minor, 2u);
  ASSERT_EQ(imp_asset_node_count(a.get()), imp_asset_node_count(b.get()));
  EXPECT_GT(imp_asset_node_count(a.get()), 1u);
  expect_same_texels(a.get(), b.get());
  for_each_depth_level(a.get(), [&](uint32_t n, uint32_t p, uint32_t l, const imp_level_info& la,
                                    const imp_depth_info&) {
    imp_level_info lb;
    ASSERT_EQ(imp_node_get_level(b.get(), n, p, l, &lb), IMP_OK);
    EXPECT_EQ(la.encoding, lb.encoding);
    EXPECT_EQ(la.origin_u, lb.origin_u);
    EXPECT_EQ(la.texel_size, lb.texel_size);
    EXPECT_EQ(la.blur_radius, lb.blur_radius);
  });
  char err[256];
  EXPECT_EQ(imp_asset_verify_payloads(b.get(), err, sizeof err), IMP_OK) << err;
  fs::remove_all(dir);
}

// Edited or damaged depth parts and attributes: each refused with a message naming the file
// and the part, the target never written.
class ExrDepthTest : public ExrTest {
 protected:
  // A 2.2 unorm8 bake with depth, one node.
  std::string write_fixture_asset() override {
    return write_depth_asset(dir_, "depth.pcso", PCSO_ENCODING_UNORM8);
  }

  // The import of `path` fails with an error containing `message`, and writes nothing.
  void expect_refused(const std::string& path, const std::string& message) {
    const std::string target = (dir_ / "never.pcso").string();
    try {
      import_exr_file(path, target);
      ADD_FAILURE() << path << " was imported";
    } catch (const ExrError& e) {
      EXPECT_TRUE(contains(e.what(), path + ": " + message)) << e.what();
    }
    EXPECT_FALSE(fs::exists(target));
  }
};

constexpr const char* kDepth3 = "node000.plane01.level3.depth";

TEST_F(ExrDepthTest, AResavedExportStillImportsExactly) {
  // write_parts keeps Y and Z as FLOAT and drops chunkCount, as another tool may.
  EXPECT_TRUE(pcso_from_exr(craft("resaved.exr", [](std::vector<Part>&) {})) == read_file(asset_));
}

TEST_F(ExrDepthTest, RefusesMissingAndUnexpectedDepthParts) {
  expect_refused(craft("missing.exr",
                       [](std::vector<Part>& parts) {
                         parts.erase(std::find_if(parts.begin(), parts.end(), [](const Part& p) {
                           return p.header.name() == kDepth3;
                         }));
                       }),
                 std::string("part ") + kDepth3 +
                     " is missing (node000.plane00.level0 declares a depth channel from level 3");
  // Depth parts in a file that declares no depth channel.
  expect_refused(craft("undeclared.exr",
                       [](std::vector<Part>& parts) {
                         erase_attribute(parts[0].header, "pcso/depthLevelBegin");
                       }),
                 "unexpected part node000.plane00.level3.depth (node000.plane00.level0 declares "
                 "no depth channel (no attribute pcso/depthLevelBegin))");
  // A depth part for a level below the first with depth.
  expect_refused(craft("below.exr",
                       [](std::vector<Part>& parts) {
                         Part extra = find_part(parts, "node000.plane00.level2");
                         extra.header.setName("node000.plane00.level2.depth");
                         parts.push_back(extra);
                       }),
                 "unexpected part node000.plane00.level2.depth (a depth part belongs to a level "
                 "from 3 up that the file holds");
  expect_refused(craft("begin.exr",
                       [](std::vector<Part>& parts) {
                         parts[0].header.insert("pcso/depthLevelBegin", Imf::IntAttribute(2));
                       }),
                 "part node000.plane00.level0: attribute pcso/depthLevelBegin = 2, but this tool "
                 "writes the depth channel from level 3 of 5");
}

TEST_F(ExrDepthTest, RefusesADepthPartOfTheWrongSizeOrLayout) {
  expect_refused(craft("size.exr",
                       [](std::vector<Part>& parts) {
                         Part& p = find_part(parts, kDepth3);
                         p.width -= 1;
                         p.pixels.resize(size_t(p.width) * p.height);
                         p.z.resize(p.pixels.size());
                       }),
                 std::string("part ") + kDepth3 + ": data window is ");
  EXPECT_TRUE(
      contains(exr_error((dir_ / "size.exr").string()), "texels, but the level's coverage is"));
  const std::string no_y = (dir_ / "no-y.exr").string();
  {  // a depth part whose channel is D, not Y
    std::vector<Part> parts = read_parts(exr_);
    std::vector<Imf::Header> headers;
    for (Part& p : parts) {
      erase_attribute(p.header, "chunkCount");
      p.header.channels() = Imf::ChannelList();
      p.header.channels().insert(p.header.name() == kDepth3 ? "D" : "Y", Imf::Channel(Imf::FLOAT));
      headers.push_back(p.header);
    }
    Imf::MultiPartOutputFile file(no_y.c_str(), headers.data(), int(headers.size()));
    for (size_t i = 0; i < parts.size(); ++i) {
      Imf::OutputPart out(file, int(i));
      Imf::FrameBuffer frame;
      frame.insert(headers[i].channels().begin().name(),
                   Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(parts[i].pixels.data()),
                              sizeof(float), sizeof(float) * parts[i].width));
      out.setFrameBuffer(frame);
      out.writePixels(parts[i].height);
    }
  }
  expect_refused(no_y, std::string("part ") + kDepth3 + ": has no channel Y");
}

TEST_F(ExrDepthTest, RefusesBadDepthAttributes) {
  auto with = [&](const std::string& name, const std::function<void(Imf::Header&)>& edit) {
    return craft(name, [&](std::vector<Part>& parts) { edit(find_part(parts, kDepth3).header); });
  };
  const std::string part = std::string("part ") + kDepth3 + ": ";
  expect_refused(with("type.exr",
                      [](Imf::Header& h) {
                        erase_attribute(h, "pcso/depthRange");
                        h.insert("pcso/depthRange", Imf::StringAttribute("1.5"));
                      }),
                 part + "attribute pcso/depthRange has type string, expected float");
  expect_refused(
      with("no-range.exr", [](Imf::Header& h) { erase_attribute(h, "pcso/depthRange"); }),
      part + "attribute pcso/depthRange is missing");
  expect_refused(
      with("negative.exr",
           [](Imf::Header& h) { h.insert("pcso/depthRange", Imf::FloatAttribute(-1.0f)); }),
      part + "attribute pcso/depthRange must be >= 0");
  expect_refused(with("nan.exr",
                      [](Imf::Header& h) {
                        h.insert("pcso/depthRange",
                                 Imf::FloatAttribute(std::numeric_limits<float>::quiet_NaN()));
                      }),
                 part + "attribute pcso/depthRange is not finite");
  expect_refused(
      with("level.exr", [](Imf::Header& h) { h.insert("pcso/level", Imf::IntAttribute(4)); }),
      part +
          "attributes pcso/node, pcso/plane and pcso/level say node 0 plane 1 "
          "level 4, but the part's name says node 0 plane 1 level 3");
  // The depth range of a plane is the same on all its levels.
  expect_refused(craft("ranges.exr",
                       [](std::vector<Part>& parts) {
                         Part& p = find_part(parts, "node000.plane01.level4.depth");
                         p.header.insert("pcso/depthRange", Imf::FloatAttribute(0.25f));
                         p.z.clear();  // so that only the attribute disagrees
                       }),
                 "part node000.plane01.level4.depth: attribute pcso/depthRange differs from "
                 "node000.plane01.level3.depth's");
  expect_refused(craft("v1.exr",
                       [](std::vector<Part>& parts) {
                         parts[0].header.insert("pcso/formatVersion",
                                                Imf::V2iAttribute(Imath::V2i(1, 0)));
                       }),
                 "part node000.plane00.level0: attribute pcso/depthLevelBegin declares a depth "
                 "channel, which format 1 does not have");
}

TEST_F(ExrDepthTest, RefusesDepthTexelsOutOfRangeAndAZThatDisagreesWithY) {
  expect_refused(craft("range.exr",
                       [](std::vector<Part>& parts) {
                         Part& p = find_part(parts, kDepth3);
                         p.pixels[1] = 1.5f;
                         p.z.clear();
                       }),
                 std::string("part ") + kDepth3 + ": texel (1, 0) = 1.500000 is outside [0, 1]");
  // Z shows the depth; an edit there alone would be lost, so it is refused.
  size_t covered = 0;
  expect_refused(craft("z.exr",
                       [&](std::vector<Part>& parts) {
                         Part& p = find_part(parts, kDepth3);
                         const Part& c = find_part(parts, "node000.plane01.level3");
                         while (c.pixels[covered] < 0.5f) ++covered;
                         p.z[covered] += 0.1f;
                       }),
                 std::string("part ") + kDepth3 + ": channel Z at texel (");
  EXPECT_TRUE(contains(exr_error((dir_ / "z.exr").string()),
                       "import reads Y (edit Y, then recompute Z or delete it)"));
  // An edit of Y with Z deleted imports, quantized with the level's encoding.
  const std::string edited = craft("edited.exr", [&](std::vector<Part>& parts) {
    Part& p = find_part(parts, kDepth3);
    p.pixels[covered] = 0.3f;
    p.z.clear();
  });
  const std::string out = (dir_ / "edited.pcso").string();
  import_exr_file(edited, out);
  const AssetPtr a = open_asset(out);
  imp_level_info level;
  ASSERT_EQ(imp_node_get_level(a.get(), 0, 1, 3, &level), IMP_OK);
  const std::vector<float> d = decode_rows(a.get(), 0, 1, 3, level, true);
  EXPECT_FLOAT_EQ(d[covered], 77.0f / 255.0f);
}

// A bc4 level's exported blocks (pcso/bc4Payload) are written back only where they decode to
// the part's texels: an edited level is encoded again, a payload that does not decode is
// dropped, one that is not hexadecimal refused.
TEST(ExrDepth, KeptBc4BlocksStandOnlyForUneditedLevels) {
  const fs::path dir = test::scratch_dir("exr-depth-bc4-kept");
  const std::string asset = write_depth_asset(dir, "a.pcso", PCSO_ENCODING_BC4);
  const std::string exr = (dir / "a.exr").string();
  export_exr_file(asset, exr);
  std::vector<Part> parts = read_parts(exr);
  const Part& coverage = find_part(parts, "node000.plane01.level3");
  const Part& depth = find_part(parts, "node000.plane01.level3.depth");
  for (const Part* part : {&coverage, &depth}) {
    EXPECT_EQ(
        part->header.typedAttribute<Imf::StringAttribute>("pcso/bc4Payload").value().size() % 2,
        0u);
  }
  const std::string edited = (dir / "edited.exr").string();
  {
    std::vector<Part> e = parts;
    Part& d = find_part(e, "node000.plane01.level3.depth");
    size_t i = 0;
    while (find_part(e, "node000.plane01.level3").pixels[i] < 0.5f) ++i;
    d.pixels[i] = 0.25f;
    d.z.clear();
    // A payload that is no BC4 payload of this level: dropped, the level encoded instead.
    find_part(e, "node000.plane02.level4")
        .header.insert("pcso/bc4Payload", Imf::StringAttribute("00ff00ff"));
    write_parts(edited, e);
    const std::vector<uint8_t> bytes = pcso_from_exr(edited);
    EXPECT_FALSE(bytes == read_file(asset));
    write_file_atomic((dir / "edited.pcso").string(), bytes);
    const AssetPtr a = open_asset((dir / "edited.pcso").string());
    imp_level_info level;
    ASSERT_EQ(imp_node_get_level(a.get(), 0, 1, 3, &level), IMP_OK);
    // The edit, BC4-encoded: within the block's error of the value asked for.
    EXPECT_NEAR(decode_rows(a.get(), 0, 1, 3, level, true)[i], 0.25f, 0.05f);
    const AssetPtr original = open_asset(asset);
    imp_level_info other;
    ASSERT_EQ(imp_node_get_level(a.get(), 0, 2, 4, &other), IMP_OK);
    EXPECT_TRUE(decode_rows(a.get(), 0, 2, 4, other, false) ==
                decode_rows(original.get(), 0, 2, 4, other, false));
  }
  std::vector<Part> e = parts;
  find_part(e, "node000.plane00.level3")
      .header.insert("pcso/bc4Payload", Imf::StringAttribute("0g"));
  write_parts((dir / "hex.exr").string(), e);
  EXPECT_TRUE(contains(exr_error((dir / "hex.exr").string()),
                       "part node000.plane00.level3: attribute pcso/bc4Payload has a character "
                       "other than a hexadecimal digit at 1"))
      << exr_error((dir / "hex.exr").string());
  fs::remove_all(dir);
}

TEST_F(ExrDepthTest, ContactSheetDrawsTheDepthChannel) {
  const AssetPtr asset = open_asset(asset_);
  ContactSheetOptions options;
  options.cell_size = 32;
  options.depth = true;
  const std::string png = (dir_ / "depth.png").string();
  const ContactSheetReport r = write_contact_sheet(asset.get(), png, options);
  EXPECT_EQ(png_size(png), (std::array<uint32_t, 2>{r.width, r.height}));
  // A file without depth has nothing to draw.
  const std::string flat = write_asset(dir_, "flat.pcso", PCSO_ENCODING_UNORM8, 2);
  const AssetPtr no_depth = open_asset(flat);
  const std::string refused = (dir_ / "refused.png").string();
  try {
    write_contact_sheet(no_depth.get(), refused, options);
    ADD_FAILURE() << "drew the depth of a file without one";
  } catch (const std::runtime_error& e) {
    EXPECT_TRUE(contains(e.what(), refused + ": the asset (format 2.1) has no depth channel"))
        << e.what();
  }
  EXPECT_FALSE(fs::exists(refused));
}

TEST_F(ExrDepthTest, CommandLineExportsImportsAndRefuses) {
  std::string out;
  const std::string exr = (dir_ / "cli.exr").string(), back = (dir_ / "cli.pcso").string();
  EXPECT_EQ(test::run_pcso_output({"export-exr", asset_, "-o", exr}, &out), 0) << out;
  EXPECT_EQ(test::run_pcso_output({"import-exr", exr, "-o", back}, &out), 0) << out;
  EXPECT_TRUE(read_file(back) == read_file(asset_));
  fs::remove(back);
  // The command line's depth contact sheet. The tool runs without LeakSanitizer's exit-time
  // check: the contact sheet loads OpenImageIO and its plug-ins (FFmpeg, GStreamer, ...),
  // whose threads are still alive when the process exits, and the sanitizer's stop-the-world
  // tracer crashes on them in a spawned tool. The drawing itself is leak-checked in this test
  // process (the test above draws the same sheet in-process).
  const std::vector<std::string> no_leak_check =
      test::environment_without({"ASAN_OPTIONS="}, {"ASAN_OPTIONS=detect_leaks=0"});
  const fs::path sheet_log = dir_ / "cli-sheet.txt";
  EXPECT_EQ(test::run_pcso({"inspect", asset_, "--contact-sheet", (dir_ / "cli.png").string(),
                            "--channel", "depth"},
                           test::ToolIo{sheet_log, {}, {}}, &no_leak_check)
                .code,
            0)
      << test::file_text(sheet_log);
  EXPECT_TRUE(fs::exists(dir_ / "cli.png"));
  const std::string missing = craft("cli-missing.exr", [](std::vector<Part>& parts) {
    parts.pop_back();  // node000.plane03.level4.depth
  });
  EXPECT_EQ(test::run_pcso_output({"import-exr", missing, "-o", back}, &out), 1) << out;
  EXPECT_TRUE(contains(out, "part node000.plane03.level4.depth is missing")) << out;
  EXPECT_FALSE(fs::exists(back));
}

// ---- the real binary --------------------------------------------------------------------

TEST_F(ExrTest, CommandLineVerifyExportImportAndBake) {
  std::string out;
  const std::string good = asset_;
  std::vector<uint8_t> bytes = read_file(asset_);
  bytes[bytes.size() - 200] ^= 0x80;
  const std::string bad = (dir_ / "bad.pcso").string();
  write_file_atomic(bad, bytes);

  EXPECT_EQ(test::run_pcso_output({"verify", good}, &out), 0) << out;
  EXPECT_TRUE(contains(out, "OK " + good)) << out;
  EXPECT_EQ(test::run_pcso_output({"verify", good, bad}, &out), 1) << out;
  EXPECT_TRUE(contains(out, "OK " + good)) << out;
  EXPECT_TRUE(contains(out, "FAIL " + bad + ": ")) << out;

  const std::string exr = (dir_ / "cli.exr").string(), back = (dir_ / "cli.pcso").string();
  EXPECT_EQ(test::run_pcso_output({"export-exr", good, "-o", exr, "--compression", "piz"}, &out), 0)
      << out;
  EXPECT_EQ(test::run_pcso_output({"import-exr", exr, "-o", back}, &out), 0) << out;
  EXPECT_TRUE(read_file(back) == read_file(good));
  const std::string missing = craft("cli-missing.exr", [](std::vector<Part>& parts) {
    parts.pop_back();  // plane03.level4
  });
  EXPECT_EQ(test::run_pcso_output({"import-exr", missing, "-o", back}, &out), 1) << out;
  EXPECT_TRUE(contains(out, "plane03.level4 is missing")) << out;

  EXPECT_EQ(test::run_pcso_output({"inspect", good, "--json"}, &out), 0) << out;
  EXPECT_TRUE(contains(out, "\"plane_count\":4")) << out;

  // bake --exr writes the EXR beside the .pcso, and it converts back to the same bytes, with
  // the depth channel too.
  const std::string obj = (dir_ / "quad.obj").string();
  std::ofstream(obj) << "v 0 0 0\nv 1 0 0\nv 1 1 0.2\nv 0 1 0\nf 1 2 3 4\n";
  const std::string baked = (dir_ / "quad.pcso").string();
  for (const bool depth : {false, true}) {
    std::vector<std::string> bake = {
        "bake", obj,        "-o", baked,        "--planes", "4",    "--resolution",
        "16",   "--levels", "5",  "--encoding", "unorm8",   "--exr"};
    bake.push_back(depth ? "--depth" : "--no-depth");
    fs::remove(dir_ / "quad.exr");
    EXPECT_EQ(test::run_pcso_output(bake, &out), 0) << out;
    ASSERT_TRUE(fs::exists(dir_ / "quad.exr")) << out;
    EXPECT_EQ(Imf::MultiPartInputFile((dir_ / "quad.exr").string().c_str()).parts(),
              depth ? 4 * (5 + 2) : 4 * 5);  // depth parts for levels 3 and 4
    EXPECT_TRUE(pcso_from_exr((dir_ / "quad.exr").string()) == read_file(baked)) << depth;
  }
}

// The command line on format 2.0: inspect shows the node tree, verify checks it, bake
// --format 1 writes 1.0 and refuses what 1.0 cannot hold, naming the mesh.
TEST(ExrTree, CommandLineInspectVerifyAndFormat1) {
  const fs::path dir = test::scratch_dir("cli-tree");
  const std::string tree = (dir / "tree.pcso").string();
  write_file_atomic(tree, serialize_pcso(test::two_sphere_tree()));
  std::string out;
  EXPECT_EQ(test::run_pcso_output({"inspect", tree, "--json"}, &out), 0) << out;
  EXPECT_TRUE(contains(out, "\"node_count\":3")) << out;
  EXPECT_TRUE(contains(out, "\"first_child\":1,\"child_count\":2,\"levels\":[2,5]")) << out;
  EXPECT_EQ(test::run_pcso_output({"inspect", tree}, &out), 0) << out;
  EXPECT_TRUE(contains(out, "3 nodes")) << out;
  EXPECT_TRUE(contains(out, "\n    node 2  levels [0, 5)")) << out;  // indented under node 0
  EXPECT_EQ(test::run_pcso_output({"verify", tree}, &out), 0) << out;
  std::vector<uint8_t> bytes = read_file(tree);
  pcso_file_header h;
  std::memcpy(&h, bytes.data(), sizeof h);
  bytes[size_t(h.nodes_offset + offsetof(pcso_node_record, child_count))] ^= 1;
  write_file_atomic(tree, bytes);
  EXPECT_EQ(test::run_pcso_output({"verify", tree}, &out), 1) << out;
  EXPECT_TRUE(contains(out, "FAIL " + tree + ": records checksum")) << out;

  const std::string obj = (dir / "quad.obj").string(), v1 = (dir / "quad.pcso").string();
  std::ofstream(obj) << "v 0 0 0\nv 1 0 0\nv 1 1 0.2\nv 0 1 0\nf 1 2 3 4\n";
  const std::vector<std::string> bake = {"bake",         obj,  "-o",       v1, "--planes", "4",
                                         "--resolution", "16", "--format", "1"};
  EXPECT_EQ(test::run_pcso_output(bake, &out), 0) << out;
  EXPECT_EQ(test::run_pcso_output({"inspect", v1, "--json"}, &out), 0) << out;
  EXPECT_TRUE(contains(out, "\"format_version\":\"1.0\"")) << out;
  std::vector<std::string> bc4 = bake;
  bc4.insert(bc4.end(), {"--encoding", "bc4"});
  EXPECT_EQ(test::run_pcso_output(bc4, &out), 1) << out;
  EXPECT_TRUE(contains(out, obj + ": encoding bc4 (5) is not in format 1.0")) << out;
  std::vector<std::string> split = bake;
  split.insert(split.end(), {"--leaf-triangles", "1"});
  EXPECT_EQ(test::run_pcso_output(split, &out), 1) << out;
  EXPECT_TRUE(contains(out, obj + ": format 1.0 holds one node")) << out;
  fs::remove_all(dir);
}

// ---- the shared meshes ------------------------------------------------------------------

TEST(ExrTestdata, SharedMeshesRoundTripThroughEXR) {
  PCSO_REQUIRE_TESTDATA();
  const fs::path dir = test::scratch_dir("exr-testdata");
  int baked = 0;
  for (const char* mesh : {"meshes/suzanne.ply", "meshes/fuze.obj", "meshes/lsys_tree.obj"}) {
    const fs::path path = test::testdata(mesh);
    if (!fs::exists(path)) continue;
    ++baked;
    BakeSettings settings = small_settings(PCSO_ENCODING_UNORM8);
    settings.resolution = 48;
    const std::string pcso_path = (dir / path.filename().replace_extension(".pcso")).string();
    bake_file(path.string(), pcso_path, settings);
    const std::string exr = (dir / path.filename().replace_extension(".exr")).string();
    export_exr_file(pcso_path, exr);
    EXPECT_TRUE(pcso_from_exr(exr) == read_file(pcso_path)) << mesh;
    EXPECT_TRUE(verify_asset(pcso_path).ok) << verify_asset(pcso_path).reason;
  }
  EXPECT_GT(baked, 0) << "none of the expected meshes is in " << test::testdata_dir();
  fs::remove_all(dir);
}

}  // namespace
}  // namespace pcso
