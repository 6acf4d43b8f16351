#include "imucal/firmware_params.hpp"

#include "imucal/input.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

namespace imucal {

std::string_view to_string(Firmware fw) { return fw == Firmware::kPx4 ? "px4" : "ardupilot"; }

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

bool parse_double(std::string_view s, double* out) {
  s = trim(s);
  if (s.empty()) return false;
  if (s.front() == '+') s.remove_prefix(1);
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
  return ec == std::errc() && p == s.data() + s.size() && std::isfinite(*out);
}

bool valid_name(std::string_view s) {
  if (s.empty() || s.size() > 16) return false;
  for (char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) return false;
  return std::isalpha(static_cast<unsigned char>(s.front())) != 0;
}

std::vector<std::string_view> split_ws(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    std::size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
    if (j > i) out.push_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

}  // namespace

Expected<ParamSet> parse_param_text(std::string_view text, std::string_view origin) {
  ParamSet out;
  std::size_t line_no = 0, pos = 0;
  while (pos <= text.size()) {
    std::size_t nl = text.find('\n', pos);
    if (nl == std::string_view::npos) nl = text.size();
    std::string_view line = text.substr(pos, nl - pos);
    pos = nl + 1;
    ++line_no;
    if (const auto h = line.find('#'); h != std::string_view::npos) line = line.substr(0, h);
    line = trim(line);
    if (line.empty()) continue;
    auto bad = [&](const std::string& why) {
      return make_error(ErrorCode::kFormat, std::string(origin) + ":" + std::to_string(line_no) + ": " + why +
                                                " in \"" + std::string(line.substr(0, 60)) + "\"");
    };
    std::string_view name, value;
    if (line.find(',') != std::string_view::npos) {  // NAME,VALUE
      const auto c = line.find(',');
      name = trim(line.substr(0, c));
      value = trim(line.substr(c + 1));
      if (const auto c2 = value.find(','); c2 != std::string_view::npos) value = trim(value.substr(0, c2));
    } else {
      const auto f = split_ws(line);
      if (f.size() >= 4 && !valid_name(f[0]) && valid_name(f[2])) {  // QGC: vehicle comp NAME VALUE TYPE
        name = f[2];
        value = f[3];
      } else if (f.size() >= 2) {
        name = f[0];
        value = f[1];
      } else {
        return bad("expected NAME VALUE");
      }
    }
    if (!valid_name(name)) return bad("\"" + std::string(name) + "\" is not a parameter name");
    double v = 0;
    if (!parse_double(value, &v)) return bad("value \"" + std::string(value) + "\" is not a finite number");
    out[std::string(name)] = v;
  }
  if (out.empty()) {
    return make_error(ErrorCode::kFormat, std::string(origin) + ": no parameters found");
  }
  return out;
}

Expected<ParamSet> load_param_file(const std::string& path) {
  auto text = read_text_file(path);
  if (!text) return make_error(ErrorCode::kIo, text.error().message + " (parameter file)");
  return parse_param_text(*text, path);
}

}  // namespace imucal
