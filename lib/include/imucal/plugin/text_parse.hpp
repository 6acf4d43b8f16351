#pragma once
// Small text helpers shared by the text readers.

#include <charconv>
#include <cmath>
#include <cstddef>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace imucal::plugin {

inline std::string_view as_text(std::span<const std::byte> b) {
  return {reinterpret_cast<const char*>(b.data()), b.size()};
}

inline std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

/// Parses a whole field as a double; false for empty, garbage or trailing characters.
/// NaN and Inf parse (the caller decides), so that they can be reported as such.
inline bool parse_number(std::string_view s, double* out) {
  s = trim(s);
  if (s.empty()) return false;
  if (s.front() == '+') s.remove_prefix(1);
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
  return ec == std::errc() && p == s.data() + s.size();
}

/// Without a leading UTF-8 byte order mark (Excel and Windows editors write one), which would
/// otherwise stick to the first field's name.
inline std::string_view strip_bom(std::string_view s) {
  if (s.substr(0, 3) == "\xEF\xBB\xBF") s.remove_prefix(3);
  return s;
}

/// The first line of a text (without a byte order mark or its end of line), at most `limit` bytes.
inline std::string_view first_line(std::string_view text, std::size_t limit = 4096) {
  text = strip_bom(text.substr(0, limit));
  const auto nl = text.find('\n');
  return trim(nl == std::string_view::npos ? text : text.substr(0, nl));
}

/// Whitespace-separated fields of a line.
inline std::vector<std::string_view> split_ws(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    std::size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t' && line[j] != '\r') ++j;
    if (j > i) out.push_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

/// Seconds to µs, rounded; false when out of range.
inline bool seconds_to_us(double t_s, long long* t_us) {
  if (!std::isfinite(t_s) || std::abs(t_s) > 9e12) return false;
  *t_us = std::llround(t_s * 1e6);
  return true;
}

}  // namespace imucal::plugin
