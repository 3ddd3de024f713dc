// PLY 1.0 (ASCII, binary little- and big-endian): our own parser.
//
// The design called for OpenMesh's PLY reader; on our test data it is not usable (checked with
// OpenMesh 9.0): it fails on fuze_binary.ply ("Unexpected end of file": a face *list* property
// other than vertex_indices is skipped as if it were one scalar), reads no face at all from
// igea_binary.ply (a "tristrips" element), silently reads 0 for a coordinate of an integer
// type, never notices an unparsable ASCII value, and keeps per-read state in a process-wide
// singleton (not thread-safe). This parser reads any element layout, decodes faces
// (fan-triangulated) and tristrips (-1 restarts a strip), skips other elements and properties
// (reported in warnings), reads each ASCII item from its own line (values beyond the header's
// are ignored and counted), and checks every claimed count against the bytes that follow the
// header before allocating, so a header claiming 10^9 vertices in 300 bytes fails at once.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "mesh_readers.h"
#include "text_scan.h"

namespace pcso::detail {
namespace {

enum class PlyType : uint8_t {
  kInt8,
  kUint8,
  kInt16,
  kUint16,
  kInt32,
  kUint32,
  kFloat32,
  kFloat64
};

size_t type_size(PlyType t) {
  switch (t) {
    case PlyType::kInt8:
    case PlyType::kUint8: return 1;
    case PlyType::kInt16:
    case PlyType::kUint16: return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32: return 4;
    case PlyType::kFloat64: return 8;
  }
  return 1;
}

bool is_integer_type(PlyType t) {
  return t != PlyType::kFloat32 && t != PlyType::kFloat64;
}

bool parse_type(std::string_view s, PlyType& t) {
  struct Name {
    const char* name;
    PlyType type;
  };
  static constexpr Name kNames[] = {
      {"char", PlyType::kInt8},       {"int8", PlyType::kInt8},       {"uchar", PlyType::kUint8},
      {"uint8", PlyType::kUint8},     {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUint16},   {"uint16", PlyType::kUint16},   {"int", PlyType::kInt32},
      {"int32", PlyType::kInt32},     {"uint", PlyType::kUint32},     {"uint32", PlyType::kUint32},
      {"float", PlyType::kFloat32},   {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
      {"float64", PlyType::kFloat64},
  };
  for (const Name& n : kNames) {
    if (s == n.name) {
      t = n.type;
      return true;
    }
  }
  return false;
}

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;  // the value type (of the items, for a list)
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;
};

struct PlyElement {
  std::string name;
  uint64_t count = 0;
  uint64_t line = 0;  // header line that declared it, for messages
  std::vector<PlyProperty> properties;

  int find(std::string_view property) const {
    for (size_t i = 0; i < properties.size(); ++i) {
      if (properties[i].name == property) return int(i);
    }
    return -1;
  }
};

enum class PlyFormat { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

struct PlyHeader {
  PlyFormat format = PlyFormat::kAscii;
  std::vector<PlyElement> elements;
  size_t body_offset = 0;
  uint64_t body_line = 0;  // line number of the first body line (ASCII)
};

PlyHeader parse_header(const std::string& name, std::string_view bytes) {
  if (bytes.size() < 3 || bytes.substr(0, 3) != "ply") {
    throw InputError(name + ": not a PLY file (it does not start with 'ply')");
  }
  PlyHeader header;
  LineScanner lines(bytes);
  std::string_view line;
  bool have_format = false, ended = false;
  while (!ended && lines.next(line)) {
    const uint64_t n = lines.line_number();
    Tokens tokens(line);
    const std::string_view keyword = tokens.next();
    if (n == 1) {
      if (keyword != "ply" || !tokens.at_end()) fail_at_line(name, n, "bad PLY magic line");
      continue;
    }
    if (keyword == "comment" || keyword == "obj_info" || keyword.empty()) continue;
    if (keyword == "format") {
      const std::string_view format = tokens.next(), version = tokens.next();
      if (format == "ascii") {
        header.format = PlyFormat::kAscii;
      } else if (format == "binary_little_endian") {
        header.format = PlyFormat::kBinaryLittleEndian;
      } else if (format == "binary_big_endian") {
        header.format = PlyFormat::kBinaryBigEndian;
      } else {
        fail_at_line(name, n, "unknown PLY format '" + printable(format) + "'");
      }
      if (version != "1.0" || !tokens.at_end()) {
        fail_at_line(name, n, "unsupported PLY version '" + printable(version) + "' (need 1.0)");
      }
      if (have_format) fail_at_line(name, n, "second format line");
      have_format = true;
    } else if (keyword == "element") {
      PlyElement element;
      element.name = std::string(tokens.next());
      const std::string_view count = tokens.next();
      if (element.name.empty() || !parse_uint64(count, element.count) || !tokens.at_end()) {
        fail_at_line(name, n, "bad element line '" + printable(line) + "'");
      }
      element.line = n;
      header.elements.push_back(std::move(element));
    } else if (keyword == "property") {
      if (header.elements.empty()) fail_at_line(name, n, "property before any element");
      PlyProperty property;
      std::string_view type = tokens.next();
      if (type == "list") {
        property.is_list = true;
        const std::string_view count_type = tokens.next();
        if (!parse_type(count_type, property.count_type) || !is_integer_type(property.count_type)) {
          fail_at_line(name, n, "bad list count type '" + printable(count_type) + "'");
        }
        type = tokens.next();
      }
      if (!parse_type(type, property.type)) {
        fail_at_line(name, n, "unknown property type '" + printable(type) + "'");
      }
      property.name = std::string(tokens.next());
      if (property.name.empty() || !tokens.at_end()) {
        fail_at_line(name, n, "bad property line '" + printable(line) + "'");
      }
      header.elements.back().properties.push_back(std::move(property));
    } else if (keyword == "end_header") {
      ended = true;
    } else {
      fail_at_line(name, n, "unexpected header line '" + printable(line) + "'");
    }
  }
  if (!ended) throw InputError(name + ": PLY header has no end_header line");
  if (!have_format) throw InputError(name + ": PLY header has no format line");
  header.body_offset = bytes.size() - lines.remaining();
  header.body_line = lines.line_number() + 1;
  return header;
}

// Refuses headers whose counts cannot fit in the bytes that follow, before anything is sized
// from them. The minimum per item is exact for binary (a list may be empty: its count alone)
// and a lower bound for ASCII (a one-character token and a separator per value).
void check_counts_against_size(const std::string& name, const PlyHeader& header,
                               uint64_t body_size) {
  const bool ascii = header.format == PlyFormat::kAscii;
  uint64_t total = 0;
  for (const PlyElement& e : header.elements) {
    uint64_t per_item = 0;
    for (const PlyProperty& p : e.properties) {
      per_item += ascii ? 2 : type_size(p.is_list ? p.count_type : p.type);
    }
    if (per_item == 0) continue;  // no properties: items occupy no bytes (and are not read)
    const uint64_t limit = (body_size + 1) / per_item;
    if (e.count > limit || total + e.count * per_item > body_size + 1) {
      fail_at_line(name, e.line,
                   "element '" + printable(e.name) + "' claims " + std::to_string(e.count) +
                       " items, at least " + std::to_string(per_item) + " bytes each, but only " +
                       std::to_string(body_size) + " bytes follow the header");
    }
    total += e.count * per_item;
  }
}

constexpr bool kHostLittleEndian = __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__;

// Binary body: values in the file's byte order, every read bounds-checked.
class BinaryValues {
 public:
  BinaryValues(const std::string& name, std::string_view body, size_t body_offset, bool big)
      : name_(name),
        begin_(reinterpret_cast<const uint8_t*>(body.data())),
        p_(begin_),
        end_(begin_ + body.size()),
        body_offset_(body_offset),
        swap_(big == kHostLittleEndian) {}

  double scalar(PlyType t) {
    const size_t size = type_size(t);
    if (size_t(end_ - p_) < size) fail("unexpected end of file");
    uint8_t raw[8];
    std::memcpy(raw, p_, size);
    p_ += size;
    if (swap_) {
      for (size_t i = 0; i < size / 2; ++i) std::swap(raw[i], raw[size - 1 - i]);
    }
    switch (t) {
      case PlyType::kInt8: return double(int8_t(raw[0]));
      case PlyType::kUint8: return double(raw[0]);
      case PlyType::kInt16: return double(load<int16_t>(raw));
      case PlyType::kUint16: return double(load<uint16_t>(raw));
      case PlyType::kInt32: return double(load<int32_t>(raw));
      case PlyType::kUint32: return double(load<uint32_t>(raw));
      case PlyType::kFloat32: return double(load<float>(raw));
      case PlyType::kFloat64: return load<double>(raw);
    }
    return 0;
  }

  void end_item() {}

  // Upper bound on the number of values of type `t` left in the file.
  uint64_t max_values(PlyType t) const { return uint64_t(end_ - p_) / type_size(t); }

  bool skip(uint64_t bytes) {
    if (uint64_t(end_ - p_) < bytes) return false;
    p_ += bytes;
    return true;
  }

  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(name_ + ": " + kind_ + " " + std::to_string(item_) + " (byte offset " +
                     std::to_string(body_offset_ + size_t(p_ - begin_)) + "): " + what);
  }
  // What is being read, for messages (kept as parts: formatting it per item would be slow).
  void set_item(const std::string& kind, uint64_t item) {
    kind_ = kind;
    item_ = item;
  }

 private:
  template <typename T>
  static T load(const uint8_t* raw) {
    T v;
    std::memcpy(&v, raw, sizeof v);
    return v;
  }

  const std::string& name_;
  const uint8_t* begin_;
  const uint8_t* p_;
  const uint8_t* end_;
  size_t body_offset_;
  bool swap_;
  std::string kind_ = "item";
  uint64_t item_ = 0;
};

// ASCII body: white-space separated values; line breaks carry no meaning for the format
// but are counted for messages.
class AsciiValues {
 public:
  AsciiValues(const std::string& name, std::string_view body, uint64_t first_line)
      : name_(name), p_(body.data()), end_(body.data() + body.size()), line_(first_line) {}

  double scalar(PlyType) {
    const std::string_view token = next_token();
    double v = 0;
    if (token.empty()) fail("unexpected end of file");
    if (!parse_double(token, v)) fail("unparsable value '" + printable(token) + "'");
    return v;
  }

  bool skip(uint64_t) { return false; }  // ASCII values must be tokenized one by one

  // Upper bound on the number of values left: each needs a character and a separator.
  uint64_t max_values(PlyType) const { return uint64_t(end_ - p_) / 2 + 1; }

  // Each item is one line. Values left on the line are ignored but counted: some writers
  // (VCG's fuze_ascii.ply) put more values on a line than their header declares.
  void end_item() {
    while (p_ != end_ && is_space(*p_)) ++p_;
    if (p_ == end_) return;
    if (*p_ != '\n') {
      ++items_with_extra_values_;
      const void* nl = std::memchr(p_, '\n', size_t(end_ - p_));
      p_ = nl ? static_cast<const char*>(nl) : end_;
      if (p_ == end_) return;
    }
    ++p_;
    ++line_;
  }
  uint64_t items_with_extra_values() const { return items_with_extra_values_; }

  [[noreturn]] void fail(const std::string& what) const {
    fail_at_line(name_, line_, kind_ + " " + std::to_string(item_) + ": " + what);
  }
  void set_item(const std::string& kind, uint64_t item) {
    kind_ = kind;
    item_ = item;
  }

 private:
  std::string_view next_token() {
    while (p_ != end_ && (is_space(*p_) || *p_ == '\n')) {
      if (*p_ == '\n') ++line_;
      ++p_;
    }
    const char* start = p_;
    while (p_ != end_ && !is_space(*p_) && *p_ != '\n') ++p_;
    return std::string_view(start, size_t(p_ - start));
  }

  const std::string& name_;
  const char* p_;
  const char* end_;
  uint64_t line_;
  std::string kind_ = "item";
  uint64_t item_ = 0;
  uint64_t items_with_extra_values_ = 0;
};

template <typename Values>
class PlyBody {
 public:
  PlyBody(const std::string& name, const PlyHeader& header, Values& values, LoadStats& stats)
      : name_(name), header_(header), values_(values), stats_(stats) {}

  Mesh read() {
    for (const PlyElement& e : header_.elements) {
      if (e.name == "vertex") {
        if (have_vertices_) fail_at_line(name_, e.line, "second vertex element");
        have_vertices_ = true;
        vertex_count_ = e.count;
      }
    }
    if (vertex_count_ > std::numeric_limits<uint32_t>::max()) {
      throw InputError(name_ + ": " + std::to_string(vertex_count_) +
                       " vertices, more than 32-bit indices can address");
    }
    for (const PlyElement& e : header_.elements) {
      if (e.properties.empty()) continue;  // nothing stored per item
      if (e.name == "vertex") {
        read_vertices(e);
      } else if (e.name == "face") {
        read_polygons(e, /*strips=*/false);
      } else if (e.name == "tristrips") {
        read_polygons(e, /*strips=*/true);
      } else {
        skip_element(e);
        if (e.count > 0) {
          stats_.warnings.push_back(name_ + ": element '" + printable(e.name) + "' (" +
                                    std::to_string(e.count) + " items) ignored");
        }
      }
    }
    return std::move(mesh_);
  }

 private:
  int64_t integer(PlyType t, const char* what) {
    const double v = values_.scalar(t);
    if (!(v == std::floor(v)) || std::fabs(v) > 9.0e15) {
      values_.fail(std::string(what) + " " + format_number(v) + " is not an integer");
    }
    return int64_t(v);
  }

  void skip_property(const PlyProperty& p) {
    if (!p.is_list) {
      values_.scalar(p.type);
      return;
    }
    const int64_t n = integer(p.count_type, "list length");
    if (n < 0) values_.fail("negative list length " + std::to_string(n));
    if (values_.skip(uint64_t(n) * type_size(p.type))) return;  // binary: n <= 2^32, no overflow
    for (int64_t i = 0; i < n; ++i) values_.scalar(p.type);
  }

  void skip_element(const PlyElement& e) {
    bool all_scalar = true;
    uint64_t row = 0;
    for (const PlyProperty& p : e.properties) {
      all_scalar = all_scalar && !p.is_list;
      row += type_size(p.type);
    }
    const std::string kind = "element '" + printable(e.name) + "' item";
    values_.set_item(kind, 0);
    // Binary rows of scalars skip in one step (the size check bounds count * row).
    if (all_scalar && values_.skip(e.count * row)) return;
    for (uint64_t i = 0; i < e.count; ++i) {
      values_.set_item(kind, i);
      for (const PlyProperty& p : e.properties) skip_property(p);
      values_.end_item();
    }
  }

  void read_vertices(const PlyElement& e) {
    int axes[3] = {e.find("x"), e.find("y"), e.find("z")};
    for (int k = 0; k < 3; ++k) {
      if (axes[k] < 0) {
        fail_at_line(name_, e.line,
                     std::string("vertex element has no '") + "xyz"[k] + "' property");
      }
      if (e.properties[size_t(axes[k])].is_list) {
        fail_at_line(name_, e.line, std::string("vertex property '") + "xyz"[k] + "' is a list");
      }
    }
    mesh_.positions.reserve(size_t(e.count));
    const std::string kind = "vertex";
    for (uint64_t i = 0; i < e.count; ++i) {
      values_.set_item(kind, i);
      double xyz[3] = {0, 0, 0};
      for (size_t j = 0; j < e.properties.size(); ++j) {
        const PlyProperty& p = e.properties[j];
        const int axis = int(j) == axes[0] ? 0 : int(j) == axes[1] ? 1 : int(j) == axes[2] ? 2 : -1;
        if (axis < 0) {
          skip_property(p);
          continue;
        }
        xyz[axis] = values_.scalar(p.type);
        if (!std::isfinite(xyz[axis])) {
          values_.fail("non-finite coordinate " + format_number(xyz[axis]));
        }
      }
      mesh_.positions.push_back({xyz[0], xyz[1], xyz[2]});
      values_.end_item();
    }
  }

  void read_polygons(const PlyElement& e, bool strips) {
    int list = e.find("vertex_indices");
    if (list < 0) list = e.find("vertex_index");
    if (list < 0 || !e.properties[size_t(list)].is_list) {
      fail_at_line(name_, e.line, "element '" + e.name + "' has no list property 'vertex_indices'");
    }
    if (!have_vertices_ && e.count > 0) {
      fail_at_line(name_, e.line, "faces but no vertex element");
    }
    if (!strips) mesh_.triangles.reserve(mesh_.triangles.size() + size_t(e.count));
    const std::string kind = strips ? "strip" : "face";
    for (uint64_t i = 0; i < e.count; ++i) {
      values_.set_item(kind, i);
      for (size_t j = 0; j < e.properties.size(); ++j) {
        if (int(j) != list) {
          skip_property(e.properties[j]);
          continue;
        }
        const PlyProperty& p = e.properties[j];
        const int64_t n = integer(p.count_type, "list length");
        if (n < 0) values_.fail("negative list length " + std::to_string(n));
        if (uint64_t(n) > values_.max_values(p.type)) {
          values_.fail("unexpected end of file (a list of " + std::to_string(n) + " indices)");
        }
        indices_.clear();
        indices_.reserve(size_t(n));  // bounded by the file size just above
        if (strips) mesh_.triangles.reserve(mesh_.triangles.size() + size_t(n));
        for (int64_t k = 0; k < n; ++k) {
          const int64_t index = integer(p.type, "vertex index");
          const bool restart = strips && index == -1;
          if (!restart && (index < 0 || uint64_t(index) >= vertex_count_)) {
            values_.fail("vertex index " + std::to_string(index) + " out of range (" +
                         std::to_string(vertex_count_) + " vertices)");
          }
          indices_.push_back(restart ? kRestart : uint32_t(index));
        }
        if (strips) {
          add_strips();
        } else {
          add_polygon(n);
        }
      }
      values_.end_item();
    }
  }

  void add_polygon(int64_t n) {
    if (n < 3) values_.fail("face has " + std::to_string(n) + " vertices, needs at least 3");
    for (size_t k = 1; k + 1 < indices_.size(); ++k) {
      mesh_.triangles.push_back({indices_[0], indices_[k], indices_[k + 1]});
    }
    stats_.triangles_read += indices_.size() - 2;
  }

  // Strips separated by -1; every other triangle is flipped to keep a consistent winding.
  // The zero-area triangles that strips use as joins are left to validation, which counts them.
  void add_strips() {
    size_t start = 0;
    while (start < indices_.size()) {
      size_t end = start;
      while (end < indices_.size() && indices_[end] != kRestart) ++end;
      for (size_t k = start; k + 2 < end; ++k) {
        const bool odd = (k - start) % 2 == 1;
        const uint32_t a = indices_[k], b = indices_[k + 1], c = indices_[k + 2];
        mesh_.triangles.push_back(odd ? std::array<uint32_t, 3>{b, a, c}
                                      : std::array<uint32_t, 3>{a, b, c});
        ++stats_.triangles_read;
      }
      start = end + 1;
    }
  }

  static constexpr uint32_t kRestart = std::numeric_limits<uint32_t>::max();

  const std::string& name_;
  const PlyHeader& header_;
  Values& values_;
  LoadStats& stats_;
  Mesh mesh_;
  bool have_vertices_ = false;
  uint64_t vertex_count_ = 0;
  std::vector<uint32_t> indices_;  // reused across faces
};

}  // namespace

Mesh read_ply(const std::string& file_name, std::string_view bytes, LoadStats& stats) {
  const PlyHeader header = parse_header(file_name, bytes);
  const std::string_view body = bytes.substr(header.body_offset);
  check_counts_against_size(file_name, header, body.size());
  if (header.format == PlyFormat::kAscii) {
    AsciiValues values(file_name, body, header.body_line);
    Mesh mesh = PlyBody<AsciiValues>(file_name, header, values, stats).read();
    if (values.items_with_extra_values() > 0) {
      stats.warnings.push_back(file_name + ": " + std::to_string(values.items_with_extra_values()) +
                               " lines have more values than the header declares (ignored)");
    }
    return mesh;
  }
  BinaryValues values(file_name, body, header.body_offset,
                      header.format == PlyFormat::kBinaryBigEndian);
  return PlyBody<BinaryValues>(file_name, header, values, stats).read();
}

}  // namespace pcso::detail
