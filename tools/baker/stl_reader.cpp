// STL, binary and ASCII: our own small parser. STL stores every triangle with its own three
// corners; they are kept as they are (no welding): the baker needs a soup, not a topology.
//
// Binary or ASCII is decided by the size, not by the "solid" prefix: many binary exporters
// start their 80-byte header with "solid", but a binary file is exactly 84 + 50 * count bytes.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <string_view>

#include "mesh_readers.h"
#include "text_scan.h"

namespace pcso::detail {
namespace {

constexpr size_t kBinaryHeader = 84;    // 80-byte comment + uint32 triangle count
constexpr size_t kBinaryTriangle = 50;  // normal, 3 corners (float32 x 12) + uint16 attribute

bool is_binary_size(std::string_view bytes, uint64_t& count) {
  if (bytes.size() < kBinaryHeader) return false;
  uint32_t n = 0;
  std::memcpy(&n, bytes.data() + 80, 4);  // little-endian on disk; our hosts are too
  count = n;
  return bytes.size() == kBinaryHeader + uint64_t(n) * kBinaryTriangle;
}

Mesh read_binary(const std::string& name, std::string_view bytes, uint64_t count,
                 LoadStats& stats) {
  if (count * 3 > std::numeric_limits<uint32_t>::max()) {
    throw InputError(name + ": " + std::to_string(count) + " triangles, too many to index");
  }
  Mesh mesh;
  mesh.positions.reserve(size_t(count) * 3);
  mesh.triangles.reserve(size_t(count));
  const char* p = bytes.data() + kBinaryHeader;
  for (uint64_t i = 0; i < count; ++i, p += kBinaryTriangle) {
    float f[9];
    std::memcpy(f, p + 12, sizeof f);  // skip the facet normal: it is recomputed if needed
    for (int k = 0; k < 9; ++k) {
      if (!std::isfinite(f[k])) {
        throw InputError(name + ": triangle " + std::to_string(i) +
                         " has a non-finite coordinate " + format_number(double(f[k])));
      }
    }
    const auto base = uint32_t(mesh.positions.size());
    for (int k = 0; k < 3; ++k) {
      mesh.positions.push_back({double(f[3 * k]), double(f[3 * k + 1]), double(f[3 * k + 2])});
    }
    mesh.triangles.push_back({base, base + 1, base + 2});
  }
  stats.triangles_read += count;
  return mesh;
}

Mesh read_ascii(const std::string& name, std::string_view bytes, LoadStats& stats) {
  const DecodedText decoded = decode_text(name, bytes);
  LineScanner lines(decoded.text);
  Mesh mesh;
  std::string_view line;
  bool in_facet = false;
  size_t facet_start = 0;  // index of the facet's first corner in mesh.positions
  uint64_t facet_line = 0;
  while (lines.next(line)) {
    const uint64_t n = lines.line_number();
    Tokens tokens(line);
    const std::string_view keyword = tokens.next();
    if (keyword.empty() || keyword == "solid" || keyword == "endsolid" || keyword == "outer" ||
        keyword == "endloop") {
      continue;  // names and loop brackets carry no geometry
    }
    if (keyword == "facet") {
      if (in_facet) fail_at_line(name, n, "facet inside a facet (missing endfacet)");
      in_facet = true;
      facet_start = mesh.positions.size();
      facet_line = n;
    } else if (keyword == "vertex") {
      if (!in_facet) fail_at_line(name, n, "vertex outside a facet");
      double xyz[3];
      for (double& c : xyz) {
        const std::string_view token = tokens.next();
        if (!parse_double(token, c)) {
          fail_at_line(name, n, "unparsable vertex coordinate '" + printable(token) + "'");
        }
        if (!std::isfinite(c)) {
          fail_at_line(name, n, "non-finite vertex coordinate '" + printable(token) + "'");
        }
      }
      if (mesh.positions.size() >= std::numeric_limits<uint32_t>::max()) {
        fail_at_line(name, n, "more vertices than 32-bit indices can address");
      }
      mesh.positions.push_back({xyz[0], xyz[1], xyz[2]});
    } else if (keyword == "endfacet") {
      if (!in_facet) fail_at_line(name, n, "endfacet without facet");
      const size_t corners = mesh.positions.size() - facet_start;
      if (corners < 3) {
        fail_at_line(name, facet_line,
                     "facet has " + std::to_string(corners) + " vertices, needs at least 3");
      }
      // Fan over polygonal facets, which some writers emit although STL means triangles.
      for (size_t k = 1; k + 1 < corners; ++k) {
        mesh.triangles.push_back(
            {uint32_t(facet_start), uint32_t(facet_start + k), uint32_t(facet_start + k + 1)});
      }
      stats.triangles_read += corners - 2;
      in_facet = false;
    } else {
      fail_at_line(name, n, "unexpected '" + printable(keyword) + "' in ASCII STL");
    }
  }
  if (in_facet) fail_at_line(name, facet_line, "facet without endfacet (truncated file?)");
  return mesh;
}

}  // namespace

Mesh read_stl(const std::string& file_name, std::string_view bytes, LoadStats& stats) {
  uint64_t count = 0;
  if (is_binary_size(bytes, count)) return read_binary(file_name, bytes, count, stats);
  const bool looks_ascii = bytes.size() >= 5 && bytes.substr(0, 5) == "solid" &&
                           std::memchr(bytes.data(), '\0', bytes.size()) == nullptr;
  if (looks_ascii) return read_ascii(file_name, bytes, stats);
  if (bytes.size() < kBinaryHeader) {
    throw InputError(file_name + ": too short for an STL file (" + std::to_string(bytes.size()) +
                     " bytes)");
  }
  throw InputError(file_name + ": binary STL header claims " + std::to_string(count) +
                   " triangles (" + std::to_string(kBinaryHeader + count * kBinaryTriangle) +
                   " bytes) but the file has " + std::to_string(bytes.size()) + " bytes");
}

}  // namespace pcso::detail
