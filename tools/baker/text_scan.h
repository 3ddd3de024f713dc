// Internal to the mesh loaders: the small text-scanning toolkit shared by the OBJ, OFF, ASCII
// PLY and ASCII STL parsers. The loaders parse whole files held in memory, so everything here
// works on std::string_view and never copies a line; numbers go through std::from_chars, which
// is locale-independent and several times faster than iostreams or strtod.
#pragma once

#include <charconv>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

#include "mesh.h"

namespace pcso::detail {

// Text of a file ready for parsing: a UTF-8 byte-order mark is skipped and UTF-16 with a
// byte-order mark is decoded to UTF-8 (some Windows exporters write it). Throws InputError
// for UTF-32 and for NUL bytes anywhere else (UTF-16 without a byte-order mark, or a binary
// file under a text extension), which would otherwise parse as garbage.
struct DecodedText {
  std::string storage;    // decoded copy, only when the input had to be converted
  std::string_view text;  // the text to parse: into `storage` or into the caller's bytes
};
DecodedText decode_text(const std::string& file_name, std::string_view bytes);

// `text` quoted for an error message: at most 40 characters, control and non-ASCII bytes
// as \xNN, so a binary file never puts raw bytes into a message.
std::string printable(std::string_view text);

// Shortest round-trip formatting of a double for messages ("0.1", "nan", "-inf").
std::string format_number(double value);

// "file:LINE: what" -- the one format for errors in text files.
[[noreturn]] void fail_at_line(const std::string& file_name, uint64_t line,
                               const std::string& what);

inline bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v';
}

// Splits text into lines ('\n', '\r\n'; a lone '\r' stays inside the line as white space)
// and counts them from 1.
class LineScanner {
 public:
  explicit LineScanner(std::string_view text) : p_(text.data()), end_(text.data() + text.size()) {}

  bool next(std::string_view& line) {
    if (p_ == end_) return false;
    const char* nl = static_cast<const char*>(std::memchr(p_, '\n', size_t(end_ - p_)));
    const char* line_end = nl ? nl : end_;
    line = std::string_view(p_, size_t(line_end - p_));
    p_ = nl ? nl + 1 : end_;
    ++line_number_;
    return true;
  }
  uint64_t line_number() const { return line_number_; }
  // Bytes not yet consumed (used by sanity checks of element counts against the file size).
  size_t remaining() const { return size_t(end_ - p_); }

 private:
  const char* p_;
  const char* end_;
  uint64_t line_number_ = 0;
};

// A cursor over one line: white-space separated tokens.
class Tokens {
 public:
  explicit Tokens(std::string_view line) : p_(line.data()), end_(line.data() + line.size()) {}

  // Next token, or an empty view at the end of the line.
  std::string_view next() {
    while (p_ != end_ && is_space(*p_)) ++p_;
    const char* start = p_;
    while (p_ != end_ && !is_space(*p_)) ++p_;
    return std::string_view(start, size_t(p_ - start));
  }
  bool at_end() {
    while (p_ != end_ && is_space(*p_)) ++p_;
    return p_ == end_;
  }
  // The rest of the line, with leading white space removed.
  std::string_view rest() {
    at_end();
    return std::string_view(p_, size_t(end_ - p_));
  }

 private:
  const char* p_;
  const char* end_;
};

// Whole-token number parsing: false unless the entire token is one number. from_chars takes
// "nan", "inf" and "infinity" (any case); callers decide whether non-finite values are
// allowed. A leading '+' (from_chars refuses it) is accepted, as C's strtod does.
template <class Number>
bool parse_number(std::string_view token, Number& out) {
  const char* first = token.data();
  const char* last = first + token.size();
  if (first != last && *first == '+') ++first;
  if (first == last) return false;
  const auto [ptr, ec] = std::from_chars(first, last, out);
  return ec == std::errc() && ptr == last;
}

inline bool parse_double(std::string_view token, double& out) {
  return parse_number(token, out);
}
inline bool parse_int64(std::string_view token, int64_t& out) {
  return parse_number(token, out);
}
inline bool parse_uint64(std::string_view token, uint64_t& out) {
  return parse_number(token, out);
}

}  // namespace pcso::detail
