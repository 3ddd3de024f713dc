// Internal to the tools: the small text-scanning toolkit shared by the OBJ, OFF, ASCII PLY
// and ASCII STL parsers and `pcso query`'s CSV reader. They parse whole files held in memory,
// so everything here works on std::string_view and never copies a line; numbers go through
// std::from_chars, which is locale-independent and several times faster than iostreams or
// strtod.
#pragma once

#include <charconv>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <type_traits>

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

// std::from_chars(first, last, out) for a float, the same answer and end, faster on the
// short decimals that CSV files are made of ("-12.375", "0.5", "3e-2"): when the digits make
// an integer m <= 2^24 and the decimal exponent e is within [-10, 10], m and 10^|e| are exact
// floats and one IEEE multiplication or division rounds m * 10^e correctly (Clinger's fast
// path). Everything else (more digits, larger exponents, "inf", "nan", "1.", ".5") goes to
// std::from_chars.
inline std::from_chars_result float_from_chars(const char* first, const char* last, float& out) {
  static constexpr float kPow10[11] = {1e0f, 1e1f, 1e2f, 1e3f, 1e4f, 1e5f,
                                       1e6f, 1e7f, 1e8f, 1e9f, 1e10f};
  const char* p = first;
  const bool negative = p != last && *p == '-';
  if (negative) ++p;
  uint64_t m = 0;
  int digits = 0, exponent = 0;
  auto is_digit = [](char c) { return c >= '0' && c <= '9'; };
  const char* const integer = p;
  for (; p != last && is_digit(*p) && digits < 19; ++p, ++digits) m = m * 10 + uint64_t(*p - '0');
  bool fast = p != integer;
  if (fast && p != last && *p == '.') {
    const char* const fraction = ++p;
    for (; p != last && is_digit(*p) && digits < 19; ++p, ++digits, --exponent) {
      m = m * 10 + uint64_t(*p - '0');
    }
    fast = p != fraction;
  }
  if (fast && p != last && (*p == 'e' || *p == 'E')) {
    const char* q = p + 1;
    const bool minus = q != last && *q == '-';
    if (q != last && (*q == '-' || *q == '+')) ++q;
    int e = 0;
    const char* const exponent_digits = q;
    for (; q != last && is_digit(*q) && q - exponent_digits < 4; ++q) e = e * 10 + (*q - '0');
    fast = q != exponent_digits;
    exponent += minus ? -e : e;
    p = q;
  }
  if (fast && (p == last || !is_digit(*p)) && m <= (uint64_t(1) << 24) && exponent >= -10 &&
      exponent <= 10) {
    const float f = static_cast<float>(m);
    const float v = exponent >= 0 ? f * kPow10[exponent] : f / kPow10[-exponent];
    out = negative ? -v : v;
    return {p, std::errc()};
  }
  return std::from_chars(first, last, out);
}

// Whole-token number parsing: false unless the entire token is one number. from_chars takes
// "nan", "inf" and "infinity" (any case); callers decide whether non-finite values are
// allowed. A leading '+' (from_chars refuses it) is accepted, as C's strtod does.
template <class Number>
bool parse_number(std::string_view token, Number& out) {
  const char* first = token.data();
  const char* last = first + token.size();
  if (first != last && *first == '+') ++first;
  if (first == last) return false;
  std::from_chars_result r;
  if constexpr (std::is_same_v<Number, float>) {
    r = float_from_chars(first, last, out);
  } else {
    r = std::from_chars(first, last, out);
  }
  return r.ec == std::errc() && r.ptr == last;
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
