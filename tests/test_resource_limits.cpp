// Resource limits end to end (docs/robustness.md, "Limits" and "Memory"): the pcso
// command line runs as a child process and its peak resident memory (ru_maxrss from wait4) is
// checked, never its time. A file that claims absurd sizes must be refused before anything is
// allocated for them, so its child stays close to the memory of `pcso --version`; a bake stays
// within the bound documented for the baker.
//
// Sanitizer builds pad every block and keep freed memory in quarantine, so the bake bound is
// checked in normal builds only; the refusals are checked everywhere, the ceiling being far
// below what the claimed sizes would need in any build.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "impostor/impostor.h"
#include "pcso_format.h"
#include "run_tool.h"
#include "sanitized.h"
#include "testdata.h"

namespace pcso {
namespace {

namespace fs = std::filesystem;

using test::kSanitized;

struct Child {
  int exit_code = -1;    // or 128 + the signal that ended it
  uint64_t peak_kb = 0;  // ru_maxrss: peak resident set, KiB
  std::string output;    // stdout and stderr
};

using test::file_text;

// Runs `pcso args...` with its output in `dir`/child.log; the environment is inherited (so the
// sanitizers' options reach the child).
Child run_pcso(const std::vector<std::string>& args, const fs::path& dir) {
  const fs::path log = dir / "child.log";
  const test::ToolExit exit = test::run_pcso(args, {log, {}, {}});
  Child child;
  child.exit_code = exit.code;
  child.peak_kb = exit.peak_kb;
  child.output = file_text(log);
  return child;
}

void write_bytes(const fs::path& p, const std::string& bytes) {
  std::ofstream(p, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
}

class ResourceLimits : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::scratch_dir("limits");
    const Child idle = run_pcso({"--version"}, dir_);
    ASSERT_EQ(idle.exit_code, 0) << idle.output;
    idle_kb_ = idle.peak_kb;
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A refusal's ceiling: the idle process plus 64 MiB, far below any claimed allocation here
  // (10^9 triangles are 12 GB of indices; 2^40 texels are a terabyte).
  void expect_refused_in_little_memory(const Child& c, const std::string& message) const {
    EXPECT_NE(c.exit_code, 0) << c.output;
    EXPECT_LT(c.exit_code, 128) << "ended by a signal: " << c.output;
    EXPECT_NE(c.output.find(message), std::string::npos) << c.output;
    EXPECT_LT(c.peak_kb, idle_kb_ + 64 * 1024) << c.output;
  }

  fs::path dir_;
  uint64_t idle_kb_ = 0;
};

TEST_F(ResourceLimits, MeshHeadersClaimingABillionTrianglesAreRefusedBeforeAllocating) {
  std::string stl(80, ' ');
  const uint32_t count = 1000000000;
  stl.append(reinterpret_cast<const char*>(&count), 4);
  stl += std::string(50, '\0');  // one triangle's worth of bytes
  write_bytes(dir_ / "huge.stl", stl);
  expect_refused_in_little_memory(
      run_pcso({"bake", (dir_ / "huge.stl").string(), "-o", (dir_ / "out").string() + "/"}, dir_),
      "huge.stl: binary STL header claims 1000000000 triangles");

  write_bytes(dir_ / "huge.ply",
              "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
              "property float y\nproperty float z\nelement face 1000000000\n"
              "property list uchar int vertex_indices\nend_header\n" +
                  std::string(36 + 13, '\0'));
  expect_refused_in_little_memory(
      run_pcso({"bake", (dir_ / "huge.ply").string(), "-o", (dir_ / "out").string() + "/"}, dir_),
      "huge.ply:7: element 'face' claims 1000000000 items");
  EXPECT_FALSE(fs::exists(dir_ / "out" / "huge.pcso"));
}

// A valid asset whose first level record is rewritten to claim 2^20 x 2^20 texels (2^40) with
// a payload of 2^40 bytes, the records checksum recomputed so that the field check sees it.
TEST_F(ResourceLimits, APcsoClaiming2To40TexelsIsRefusedBeforeAllocating) {
  std::string bytes = file_text(fs::path(PCSO_SOURCE_DIR) / "tests/golden/pcso-v1.0-unorm8.pcso");
  ASSERT_GE(bytes.size(), sizeof(pcso_file_header));
  pcso_file_header h;
  std::memcpy(&h, bytes.data(), sizeof h);
  ASSERT_LE(h.levels_offset + sizeof(pcso_level_record), bytes.size());
  pcso_level_record r;
  std::memcpy(&r, bytes.data() + h.levels_offset, sizeof r);
  r.width = r.height = 1u << 20;
  r.encoding = PCSO_ENCODING_UNORM8;
  r.payload_size = uint64_t(1) << 40;
  std::memcpy(bytes.data() + h.levels_offset, &r, sizeof r);
  h.records_checksum = 0;
  std::memcpy(bytes.data(), &h, sizeof h);
  h.records_checksum = imp_checksum64(bytes.data(), size_t(h.records_size), 0);
  std::memcpy(bytes.data(), &h, sizeof h);
  write_bytes(dir_ / "huge.pcso", bytes);
  expect_refused_in_little_memory(run_pcso({"verify", (dir_ / "huge.pcso").string()}, dir_),
                                  "1048576 x 1048576");
}

// The documented bound on the baker's peak memory (docs/robustness.md, "Memory"), in bytes, for
// one or two threads: 12 MiB + 7 x the .pcso's size + 2 x the mesh file's size + (40 + 24 x
// threads) bytes per triangle. Measured peaks on the shared meshes and the sample assets were
// 63% to 90% of it. The bake runs on two threads whatever the machine, so that the check does
// not depend on its core count.
uint64_t bake_bound(uint64_t output_bytes, uint64_t mesh_bytes, uint64_t triangles,
                    uint64_t threads) {
  return (uint64_t(12) << 20) + 7 * output_bytes + 2 * mesh_bytes + (40 + 24 * threads) * triangles;
}

TEST_F(ResourceLimits, BakePeakMemoryStaysWithinTheDocumentedBound) {
  if (kSanitized) GTEST_SKIP() << "sanitizer allocators pad blocks and keep freed memory";
  const fs::path mesh = fs::path(PCSO_SOURCE_DIR) / "tests/golden/golden_source.obj";
  for (const auto& [planes, resolution] : {std::pair{"144", "64"}, std::pair{"16", "512"}}) {
    SCOPED_TRACE(std::string(planes) + " x " + resolution);
    const fs::path out = dir_ / "bound.pcso";
    const Child c = run_pcso({"bake", mesh.string(), "-o", out.string(), "--planes", planes,
                              "--resolution", resolution, "--threads", "2", "--encoding", "unorm8"},
                             dir_);
    ASSERT_EQ(c.exit_code, 0) << c.output;
    const size_t at = c.output.find(" triangles (");
    ASSERT_NE(at, std::string::npos) << c.output;
    const uint64_t triangles = std::stoull(c.output.substr(c.output.rfind(' ', at - 1) + 1));
    const uint64_t bound = bake_bound(fs::file_size(out), fs::file_size(mesh), triangles, 2);
    EXPECT_LE(c.peak_kb * 1024, bound) << c.output;
  }
}

}  // namespace
}  // namespace pcso
