// Object File Format (ASCII): our own small parser, line based like OBJ. The header keyword
// may carry the ST/C/N prefixes (texture coordinates, colours and normals after x y z, which
// are ignored); 4D, nD and binary OFF are refused. The counts line is checked against the
// file size before anything is allocated (malformed/OutOfMemory.off claims 3.5e11 vertices
// in 309 bytes). OpenMesh's OFF reader reads counts with iostreams and reserves whatever
// they say, so it is not used.
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "mesh_readers.h"
#include "text_scan.h"

namespace pcso::detail {
namespace {

// The OFF keyword with its optional prefixes: [ST][C][N][4][n]OFF.
bool parse_keyword(std::string_view keyword, bool& unsupported_dimension) {
  if (keyword.size() < 3 || keyword.substr(keyword.size() - 3) != "OFF") return false;
  std::string_view prefix = keyword.substr(0, keyword.size() - 3);
  auto eat = [&](std::string_view p) {
    if (prefix.substr(0, p.size()) != p) return false;
    prefix.remove_prefix(p.size());
    return true;
  };
  eat("ST");
  eat("C");
  eat("N");
  const bool four = eat("4");
  const bool n = eat("n");
  unsupported_dimension = four || n;
  return prefix.empty();
}

// Next line holding data: comments ('#' to the end of the line) and blank lines skipped.
bool next_data_line(LineScanner& lines, Tokens& tokens) {
  std::string_view line;
  while (lines.next(line)) {
    line = line.substr(0, line.find('#'));
    tokens = Tokens(line);
    if (!tokens.at_end()) return true;
  }
  return false;
}

struct OffCounts {
  uint64_t vertices = 0, faces = 0;
};

// The keyword and the counts line, checked against the bytes that follow them.
OffCounts read_header(const std::string& file_name, LineScanner& lines, Tokens& tokens) {
  if (!next_data_line(lines, tokens)) throw InputError(file_name + ": empty OFF file");
  bool unsupported_dimension = false;
  const std::string_view keyword = tokens.next();
  if (!parse_keyword(keyword, unsupported_dimension)) {
    fail_at_line(file_name, lines.line_number(),
                 "not an OFF file (first keyword '" + printable(keyword) + "')");
  }
  if (unsupported_dimension) {
    fail_at_line(file_name, lines.line_number(),
                 "'" + std::string(keyword) + "': only 3D OFF files are supported");
  }
  if (tokens.at_end() && !next_data_line(lines, tokens)) {
    throw InputError(file_name + ": OFF file has no counts line");
  }
  // The counts may follow the keyword on its line; "OFF BINARY" is the binary variant.
  const uint64_t counts_line = lines.line_number();
  const std::string_view first = tokens.next();
  if (first == "BINARY") fail_at_line(file_name, counts_line, "binary OFF is not supported");
  uint64_t vertex_count = 0, face_count = 0, edge_count = 0;
  const std::string_view second = tokens.next(), third = tokens.next();
  if (!parse_uint64(first, vertex_count) || !parse_uint64(second, face_count) ||
      (!third.empty() && !parse_uint64(third, edge_count)) || !tokens.at_end()) {
    fail_at_line(file_name, counts_line,
                 "bad counts line (expected 'vertices faces edges'): '" + printable(first) + " " +
                     printable(second) + " " + printable(third) + "'");
  }
  // A vertex line is at least "0 0 0\n" (6 bytes), a face line at least "3 0 1 2\n" (8).
  const uint64_t available = lines.remaining() + 1;
  if (vertex_count > available / 6 || face_count > available / 8 ||
      vertex_count * 6 + face_count * 8 > available) {
    fail_at_line(file_name, counts_line,
                 "header claims " + std::to_string(vertex_count) + " vertices and " +
                     std::to_string(face_count) + " faces, but only " +
                     std::to_string(lines.remaining()) + " bytes follow");
  }

  if (vertex_count > std::numeric_limits<uint32_t>::max()) {
    fail_at_line(file_name, counts_line,
                 std::to_string(vertex_count) + " vertices, more than 32-bit indices can address");
  }
  return {vertex_count, face_count};
}

void read_vertices(const std::string& file_name, uint64_t vertex_count, LineScanner& lines,
                   Tokens& tokens, Mesh& mesh) {
  mesh.positions.reserve(size_t(vertex_count));
  for (uint64_t i = 0; i < vertex_count; ++i) {
    if (!next_data_line(lines, tokens)) {
      throw InputError(file_name + ": file ends after " + std::to_string(i) + " of " +
                       std::to_string(vertex_count) + " vertices");
    }
    double xyz[3];
    for (double& c : xyz) {
      const std::string_view token = tokens.next();
      if (!parse_double(token, c)) {
        fail_at_line(
            file_name, lines.line_number(),
            "vertex " + std::to_string(i) + ": unparsable coordinate '" + printable(token) + "'");
      }
      if (!std::isfinite(c)) {
        fail_at_line(file_name, lines.line_number(),
                     "vertex " + std::to_string(i) + " has a non-finite coordinate '" +
                         printable(token) + "'");
      }
    }
    mesh.positions.push_back({xyz[0], xyz[1], xyz[2]});
  }
}

// Face i's vertex indices (its count first; anything after the indices is a colour).
void read_face(const std::string& file_name, uint64_t i, uint64_t vertex_count, uint64_t line,
               Tokens& tokens, std::vector<uint32_t>& face) {
  uint64_t n = 0;
  const std::string_view count = tokens.next();
  if (!parse_uint64(count, n)) {
    fail_at_line(file_name, line,
                 "face " + std::to_string(i) + ": bad vertex count '" + printable(count) + "'");
  }
  if (n < 3) {
    fail_at_line(
        file_name, line,
        "face " + std::to_string(i) + " has " + std::to_string(n) + " vertices, needs at least 3");
  }
  face.clear();
  for (uint64_t k = 0; k < n; ++k) {
    const std::string_view token = tokens.next();
    uint64_t index = 0;
    if (token.empty()) {
      fail_at_line(file_name, line,
                   "face " + std::to_string(i) + " lists " + std::to_string(k) + " of " +
                       std::to_string(n) + " vertex indices");
    }
    if (!parse_uint64(token, index) || index >= vertex_count) {
      fail_at_line(file_name, line,
                   "face " + std::to_string(i) + ": vertex index '" + printable(token) +
                       "' out of range (" + std::to_string(vertex_count) + " vertices)");
    }
    face.push_back(uint32_t(index));
  }
}

}  // namespace

Mesh read_off(const std::string& file_name, std::string_view bytes, LoadStats& stats) {
  const DecodedText decoded = decode_text(file_name, bytes);
  LineScanner lines(decoded.text);
  Tokens tokens{std::string_view()};
  const OffCounts counts = read_header(file_name, lines, tokens);
  Mesh mesh;
  read_vertices(file_name, counts.vertices, lines, tokens, mesh);
  std::vector<uint32_t> face;
  for (uint64_t i = 0; i < counts.faces; ++i) {
    if (!next_data_line(lines, tokens)) {
      throw InputError(file_name + ": file ends after " + std::to_string(i) + " of " +
                       std::to_string(counts.faces) + " faces");
    }
    read_face(file_name, i, counts.vertices, lines.line_number(), tokens, face);
    for (size_t k = 1; k + 1 < face.size(); ++k) {
      mesh.triangles.push_back({face[0], face[k], face[k + 1]});
    }
    stats.triangles_read += face.size() - 2;
  }
  return mesh;
}

}  // namespace pcso::detail
