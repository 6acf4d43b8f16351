#include "imucal/firmware_params.hpp"

#include "imucal/input.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "imucal/plugin/text_parse.hpp"

namespace imucal {

std::string_view to_string(Firmware fw) { return fw == Firmware::kPx4 ? "px4" : "ardupilot"; }

std::optional<Firmware> firmware_from_string(std::string_view name) {
  for (Firmware fw : {Firmware::kPx4, Firmware::kArduPilot})
    if (name == to_string(fw)) return fw;
  return std::nullopt;
}

std::string_view display_name(Firmware fw) { return fw == Firmware::kPx4 ? "PX4" : "ArduPilot"; }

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

bool parse_int(std::string_view s, int* out) {
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
  return ec == std::errc() && p == s.data() + s.size();
}

// "0,1", "-12,5": a number written with a decimal comma.
bool decimal_comma(std::string_view v) {
  if (!v.empty() && (v.front() == '-' || v.front() == '+')) v.remove_prefix(1);
  const auto c = v.find(',');
  if (c == 0 || c == std::string_view::npos || c + 1 == v.size()) return false;
  for (std::size_t i = 0; i < v.size(); ++i)
    if (i != c && !std::isdigit(static_cast<unsigned char>(v[i]))) return false;
  return true;
}

// One non-empty, comment-free line; an empty string is success, otherwise the reason.
std::string parse_line(std::string_view line, ParamEntry* e) {
  std::string_view name, value;
  const auto c = line.find(',');
  if (c != std::string_view::npos && valid_name(trim(line.substr(0, c)))) {  // NAME,VALUE
    name = trim(line.substr(0, c));
    value = trim(line.substr(c + 1));
  } else {
    const auto f = split_ws(line);
    if (f.size() >= 4 && !valid_name(f[0]) && valid_name(f[2])) {  // QGC: vehicle comp NAME VALUE TYPE
      if (!parse_int(f[0], &e->vehicle) || !parse_int(f[1], &e->component))
        return "expected the vehicle and component ids before the name";
      if (f.size() > 5) return "expected vehicle, component, NAME, VALUE, TYPE; got " + std::to_string(f.size()) + " fields";
      if (f.size() == 5 && (!parse_int(f[4], &e->type) || e->type < 1 || e->type > 10))
        return "type \"" + std::string(f[4]) + "\" is not a MAV_PARAM_TYPE (1..10)";
      name = f[2];
      value = f[3];
    } else if (f.size() == 2) {
      name = f[0];
      value = f[1];
    } else {
      return f.size() < 2 ? "expected NAME VALUE" : "expected NAME VALUE; got " + std::to_string(f.size()) + " fields";
    }
  }
  if (!valid_name(name)) return "\"" + std::string(name) + "\" is not a parameter name";
  if (decimal_comma(value)) {
    std::string dot(value);
    dot[dot.find(',')] = '.';
    return "value \"" + std::string(value) + "\" has a decimal comma (write " + dot + ")";
  }
  if (value.find(',') != std::string_view::npos) return "expected one value after the name, got \"" + std::string(value) + "\"";
  if (!parse_double(value, &e->value)) return "value \"" + std::string(value) + "\" is not a finite number";
  if (e->type >= 1 && e->type <= 8 && e->value != std::floor(e->value))
    return "value " + std::string(value) + " is not a whole number, but its type (" + std::to_string(e->type) + ") is an integer";
  e->name = std::string(name);
  return {};
}

}  // namespace

Expected<ParamFile> parse_param_file(std::string_view text, std::string_view origin) {
  ParamFile out;
  out.origin = std::string(origin);
  text = plugin::strip_bom(text);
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
    ParamEntry e;
    e.line = line_no;
    if (std::string why = parse_line(line, &e); !why.empty()) {
      return make_error(ErrorCode::kFormat, std::string(origin) + ":" + std::to_string(line_no) + ": " + why + " in \"" +
                                                std::string(line.substr(0, 60)) + "\"");
    }
    if (e.vehicle >= 0 && std::find(out.vehicles.begin(), out.vehicles.end(), e.vehicle) == out.vehicles.end())
      out.vehicles.push_back(e.vehicle);
    out.entries.push_back(std::move(e));
  }
  if (out.entries.empty()) return make_error(ErrorCode::kFormat, std::string(origin) + ": no parameters found");
  return out;
}

Expected<ParamSet> parse_param_text(std::string_view text, std::string_view origin) {
  auto f = parse_param_file(text, origin);
  if (!f) return f.error();
  ParamSet out;
  for (const ParamEntry& e : f->entries) out[e.name] = e.value;
  return out;
}

Expected<ParamSet> load_param_file(const std::string& path) {
  auto text = read_text_file(path);
  if (!text) return make_error(ErrorCode::kIo, text.error().message + " (parameter file)");
  return parse_param_text(*text, path);
}

}  // namespace imucal
