#include "text_scan.h"

#include <cstdio>
#include <cstring>

namespace pcso::detail {
namespace {

void append_utf8(std::string& out, uint32_t cp) {
  if (cp < 0x80) {
    out.push_back(char(cp));
  } else if (cp < 0x800) {
    out.push_back(char(0xC0 | (cp >> 6)));
    out.push_back(char(0x80 | (cp & 0x3F)));
  } else if (cp < 0x10000) {
    out.push_back(char(0xE0 | (cp >> 12)));
    out.push_back(char(0x80 | ((cp >> 6) & 0x3F)));
    out.push_back(char(0x80 | (cp & 0x3F)));
  } else {
    out.push_back(char(0xF0 | (cp >> 18)));
    out.push_back(char(0x80 | ((cp >> 12) & 0x3F)));
    out.push_back(char(0x80 | ((cp >> 6) & 0x3F)));
    out.push_back(char(0x80 | (cp & 0x3F)));
  }
}

uint64_t line_of_offset(std::string_view text, size_t offset) {
  uint64_t line = 1;
  for (size_t i = 0; i < offset && i < text.size(); ++i) line += text[i] == '\n';
  return line;
}

void reject_nul(const std::string& file_name, std::string_view text, const char* how) {
  if (text.empty()) return;  // an empty view's data() may be NULL, which memchr must not get
  const void* nul = std::memchr(text.data(), '\0', text.size());
  if (!nul) return;
  const size_t offset = size_t(static_cast<const char*>(nul) - text.data());
  fail_at_line(file_name, line_of_offset(text, offset),
               "NUL byte at " + std::string(how) + "offset " + std::to_string(offset) +
                   ": not a text file (UTF-16 without a byte-order mark, or binary data)");
}

// UTF-16 to UTF-8; unpaired surrogates become U+FFFD rather than failing the whole file,
// since they can only occur in comments and names, which the parsers ignore.
std::string utf16_to_utf8(std::string_view bytes, bool big_endian) {
  std::string out;
  out.reserve(bytes.size() / 2);
  auto unit = [&](size_t i) {
    const auto b0 = uint32_t(uint8_t(bytes[i])), b1 = uint32_t(uint8_t(bytes[i + 1]));
    return big_endian ? (b0 << 8 | b1) : (b1 << 8 | b0);
  };
  for (size_t i = 0; i + 1 < bytes.size(); i += 2) {
    uint32_t cp = unit(i);
    if (cp >= 0xD800 && cp < 0xDC00 && i + 3 < bytes.size()) {
      const uint32_t low = unit(i + 2);
      if (low >= 0xDC00 && low < 0xE000) {
        cp = 0x10000 + ((cp - 0xD800) << 10) + (low - 0xDC00);
        i += 2;
      } else {
        cp = 0xFFFD;
      }
    } else if (cp >= 0xD800 && cp < 0xE000) {
      cp = 0xFFFD;
    }
    append_utf8(out, cp);
  }
  return out;
}

}  // namespace

DecodedText decode_text(const std::string& file_name, std::string_view bytes) {
  DecodedText result;
  auto starts_with = [&](std::string_view prefix) {
    return bytes.size() >= prefix.size() && bytes.substr(0, prefix.size()) == prefix;
  };
  using namespace std::string_view_literals;
  if (starts_with("\xFF\xFE\0\0"sv) || starts_with("\0\0\xFE\xFF"sv)) {
    throw InputError(file_name + ": UTF-32 text is not supported (save the file as UTF-8)");
  }
  const bool le = starts_with("\xFF\xFE"sv), be = starts_with("\xFE\xFF"sv);
  if (le || be) {
    if (bytes.size() % 2 != 0) {
      throw InputError(file_name + ": UTF-16 text with an odd number of bytes (" +
                       std::to_string(bytes.size()) + "): truncated file?");
    }
    result.storage = utf16_to_utf8(bytes.substr(2), be);
    result.text = result.storage;
    reject_nul(file_name, result.text, "decoded UTF-16 ");
    return result;
  }
  if (starts_with("\xEF\xBB\xBF"sv)) bytes.remove_prefix(3);
  reject_nul(file_name, bytes, "");
  result.text = bytes;
  return result;
}

std::string printable(std::string_view text) {
  constexpr size_t kMax = 40;
  std::string out;
  for (size_t i = 0; i < text.size() && i < kMax; ++i) {
    const auto c = uint8_t(text[i]);
    if (c >= 0x20 && c < 0x7F) {
      out.push_back(char(c));
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02X", unsigned(c));
      out += buf;
    }
  }
  if (text.size() > kMax) out += "...";
  return out;
}

std::string format_number(double value) {
  char buf[32];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, value);
  return ec == std::errc() ? std::string(buf, ptr) : std::string("?");
}

void fail_at_line(const std::string& file_name, uint64_t line, const std::string& what) {
  throw InputError(file_name + ":" + std::to_string(line) + ": " + what);
}

}  // namespace pcso::detail
