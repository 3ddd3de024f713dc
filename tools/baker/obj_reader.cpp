// Wavefront OBJ: our own parser rather than OpenMesh's, for speed (one pass over the file in
// memory, no iostreams) and for errors that name the line and the offending value.
//
// Geometry read: `v x y z` (a w or colour components after x y z are ignored) and `f` with
// `v`, `v/vt`, `v//vn` or `v/vt/vn` references, absolute (1-based) or relative (negative),
// which must refer to vertices defined earlier in the file (as the format specifies). Polygons
// are fan-triangulated from their first vertex: exact for convex polygons, and for the
// non-convex ones a fan may cover a little outside the polygon -- acceptable for occluders
// (exporters triangulate anything that matters). Everything else is ignored but counted in
// warnings when it could be geometry: `l`/`p` elements, free-form curves and surfaces, unknown
// keywords, and texture/normal references that point nowhere (we do not need them, so they
// do not fail the load). Line continuations ('\' at the end of a line) are not supported.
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

// A count of ignored records and where the first one was, for one warning at the end.
struct IgnoredRecords {
  uint64_t count = 0;
  uint64_t first_line = 0;
  std::string first_keyword;

  void note(uint64_t line, std::string_view keyword) {
    if (count++ == 0) {
      first_line = line;
      first_keyword = std::string(keyword);
    }
  }
};

class ObjParser {
 public:
  ObjParser(const std::string& file_name, LoadStats& stats) : name_(file_name), stats_(stats) {}

  Mesh parse(std::string_view text) {
    LineScanner lines(text);
    std::string_view line;
    while (lines.next(line)) {
      line_ = lines.line_number();
      Tokens tokens(line);
      const std::string_view keyword = tokens.next();
      if (keyword.empty() || keyword[0] == '#') continue;
      if (keyword == "v") {
        parse_vertex(tokens);
      } else if (keyword == "f" || keyword == "fo") {  // "fo": old synonym of "f"
        parse_face(tokens);
      } else if (keyword == "vt") {
        ++texcoord_count_;
      } else if (keyword == "vn") {
        ++normal_count_;
      } else if (keyword == "vp") {
        // Parameter-space vertices of free-form geometry: counted with the free-form records.
      } else if (keyword == "l" || keyword == "p") {
        points_and_lines_.note(line_, keyword);
      } else if (is_grouping_or_display(keyword)) {
        // o, g, s, usemtl, mtllib, ...: names and rendering state, nothing to occlude.
      } else if (is_free_form(keyword)) {
        free_form_.note(line_, keyword);
      } else {
        unknown_.note(line_, keyword);
      }
    }
    add_warnings();
    return std::move(mesh_);
  }

 private:
  static bool is_grouping_or_display(std::string_view k) {
    return k == "o" || k == "g" || k == "s" || k == "mg" || k == "usemtl" || k == "mtllib" ||
           k == "usemap" || k == "maplib" || k == "lod" || k == "bevel" || k == "c_interp" ||
           k == "d_interp" || k == "shadow_obj" || k == "trace_obj" || k == "ctech" ||
           k == "stech" || k == "call" || k == "csh";
  }
  static bool is_free_form(std::string_view k) {
    return k == "cstype" || k == "deg" || k == "bmat" || k == "step" || k == "curv" ||
           k == "curv2" || k == "surf" || k == "parm" || k == "trim" || k == "hole" ||
           k == "scrv" || k == "sp" || k == "end" || k == "con";
  }

  [[noreturn]] void fail(const std::string& what) const { fail_at_line(name_, line_, what); }

  void parse_vertex(Tokens& tokens) {
    double xyz[3];
    for (int k = 0; k < 3; ++k) {
      const std::string_view token = tokens.next();
      if (token.empty() || token[0] == '#') {
        fail("vertex has " + std::to_string(k) + " coordinates, needs 3");
      }
      if (!parse_double(token, xyz[k])) {
        fail("unparsable vertex coordinate '" + printable(token) + "'");
      }
      if (!std::isfinite(xyz[k])) {
        fail("vertex " + std::to_string(mesh_.positions.size() + 1) +
             " has a non-finite coordinate '" + printable(token) + "'");
      }
    }
    if (mesh_.positions.size() >= std::numeric_limits<uint32_t>::max()) {
      fail("more vertices than 32-bit indices can address");
    }
    mesh_.positions.push_back({xyz[0], xyz[1], xyz[2]});
  }

  // Resolves a 1-based or negative (relative) OBJ reference to a 0-based index; false if it
  // does not point at one of the `count` elements defined so far (`why` says how).
  static bool resolve(int64_t raw, uint64_t count, uint64_t& index, std::string& why) {
    if (raw > 0 && uint64_t(raw) <= count) {
      index = uint64_t(raw) - 1;
      return true;
    }
    if (raw < 0 && raw != std::numeric_limits<int64_t>::min() && uint64_t(-raw) <= count) {
      index = count - uint64_t(-raw);
      return true;
    }
    if (raw == 0) {
      why = "index 0 is invalid (OBJ indices start at 1)";
    } else if (raw > 0) {
      why = "index " + std::to_string(raw) + " out of range (" + std::to_string(count) +
            " defined so far)";
    } else {
      why = "relative index " + std::to_string(raw) + " points before the first one (" +
            std::to_string(count) + " defined so far)";
    }
    return false;
  }

  // An optional texture or normal reference: checked so that a broken file is reported, but
  // only as a warning since the baker does not use them.
  void check_aux_reference(std::string_view part, uint64_t count, const char* what) {
    if (part.empty()) return;
    int64_t raw = 0;
    if (!parse_int64(part, raw)) {
      fail(std::string("unparsable ") + what + " index '" + printable(part) + "'");
    }
    uint64_t index = 0;
    std::string why;
    if (!resolve(raw, count, index, why)) {
      if (bad_aux_refs_++ == 0) {
        first_bad_aux_ = name_ + ":" + std::to_string(line_) + ": " + what + " " + why;
      }
    }
  }

  void parse_face(Tokens& tokens) {
    face_.clear();
    for (std::string_view token = tokens.next(); !token.empty() && token[0] != '#';
         token = tokens.next()) {
      const size_t slash1 = token.find('/');
      const std::string_view vertex_part = token.substr(0, slash1);
      int64_t raw = 0;
      if (!parse_int64(vertex_part, raw)) {
        fail("unparsable face vertex '" + printable(token) + "'");
      }
      uint64_t index = 0;
      std::string why;
      if (!resolve(raw, mesh_.positions.size(), index, why)) fail("face vertex " + why);
      face_.push_back(uint32_t(index));
      if (slash1 != std::string_view::npos) {
        const std::string_view rest = token.substr(slash1 + 1);
        const size_t slash2 = rest.find('/');
        check_aux_reference(rest.substr(0, slash2), texcoord_count_, "texture");
        if (slash2 != std::string_view::npos) {
          const std::string_view normal = rest.substr(slash2 + 1);
          if (normal.find('/') != std::string_view::npos) {
            fail("face vertex '" + printable(token) + "' has more than three parts");
          }
          check_aux_reference(normal, normal_count_, "normal");
        }
      }
    }
    if (face_.size() < 3) {
      fail("face has " + std::to_string(face_.size()) + " vertices, needs at least 3");
    }
    for (size_t i = 1; i + 1 < face_.size(); ++i) {
      mesh_.triangles.push_back({face_[0], face_[i], face_[i + 1]});
    }
    stats_.triangles_read += face_.size() - 2;
  }

  void warn_ignored(const IgnoredRecords& records, const std::string& what) {
    if (records.count == 0) return;
    stats_.warnings.push_back(name_ + ": " + std::to_string(records.count) + " " + what +
                              " ignored (first: '" + printable(records.first_keyword) +
                              "' at line " + std::to_string(records.first_line) + ")");
  }

  void add_warnings() {
    warn_ignored(points_and_lines_, "point/line elements");
    warn_ignored(free_form_, "free-form curve/surface records (not supported)");
    warn_ignored(unknown_, "records with unknown keywords");
    if (bad_aux_refs_ > 0) {
      stats_.warnings.push_back(
          name_ + ": " + std::to_string(bad_aux_refs_) +
          " texture/normal references point nowhere (ignored); first: " + first_bad_aux_);
    }
  }

  const std::string& name_;
  LoadStats& stats_;
  Mesh mesh_;
  uint64_t line_ = 0;
  uint64_t texcoord_count_ = 0;
  uint64_t normal_count_ = 0;
  uint64_t bad_aux_refs_ = 0;
  std::string first_bad_aux_;
  IgnoredRecords points_and_lines_, free_form_, unknown_;
  std::vector<uint32_t> face_;  // reused across faces: no allocation per line
};

}  // namespace

Mesh read_obj(const std::string& file_name, std::string_view bytes, LoadStats& stats) {
  const DecodedText decoded = decode_text(file_name, bytes);
  return ObjParser(file_name, stats).parse(decoded.text);
}

}  // namespace pcso::detail
