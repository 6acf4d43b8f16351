// A parameter file checked before it undoes a calibration: one vehicle, every name once, and
// the calibration parameters imucal reads within what any firmware stores (a file of two
// vehicles, a repeated name or a 2.5 rotation would otherwise silently pick a value).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "imucal/firmware_params.hpp"
#include "imucal/input.hpp"

namespace imucal {
namespace {

// Pattern characters: '#' one digit, '?' an optional digit, '@' one of X, Y, Z.
bool matches(std::string_view pat, std::string_view name) {
  if (pat.empty()) return name.empty();
  const char p = pat.front();
  if (p == '?') {
    if (!name.empty() && std::isdigit(static_cast<unsigned char>(name.front())) && matches(pat.substr(1), name.substr(1))) return true;
    return matches(pat.substr(1), name);
  }
  if (name.empty()) return false;
  const char c = name.front();
  const bool ok = p == '#' ? std::isdigit(static_cast<unsigned char>(c)) != 0 : p == '@' ? (c == 'X' || c == 'Y' || c == 'Z') : p == c;
  return ok && matches(pat.substr(1), name.substr(1));
}

enum class Kind { kRange, kScale, kRotation, kWhole };

struct Rule {
  const char* pattern;
  Kind kind;
  double lo = 0, hi = 0;  // kRange: [lo, hi]; kScale: 0 (not calibrated) or [lo, hi]
  const char* what = "";
};

// What a calibration parameter can hold, far wider than any calibration produces (absurd
// beyond): accelerometer offsets of 2 g (an accelerometer further off is broken, and PX4 and
// ArduPilot refuse offsets of more than 1 g), 10 rad/s, 20 G; scales 0.1..10; off-diagonals ±5; board angles ±360°.
constexpr double kAccelOffsetMax_mps2 = 2 * 9.80665;
const Rule kRules[] = {
    {"CAL_ACC#_@OFF", Kind::kRange, -kAccelOffsetMax_mps2, kAccelOffsetMax_mps2, "an accelerometer offset, m/s^2"},
    {"CAL_GYRO#_@OFF", Kind::kRange, -10, 10, "a gyro offset, rad/s"},
    {"CAL_MAG#_@OFF", Kind::kRange, -20, 20, "a magnetometer offset, gauss"},
    {"CAL_ACC#_@SCALE", Kind::kRange, 0.1, 10, "a scale"},
    {"CAL_MAG#_@SCALE", Kind::kRange, 0.1, 10, "a scale"},
    {"CAL_MAG#_@ODIAG", Kind::kRange, -5, 5, "an off-diagonal term"},
    {"CAL_ACC#_ROT", Kind::kRotation},
    {"CAL_GYRO#_ROT", Kind::kRotation},
    {"CAL_MAG#_ROT", Kind::kRotation},
    {"SENS_BOARD_ROT", Kind::kRotation},
    {"SENS_BOARD_@_OFF", Kind::kRange, -360, 360, "a board angle, degrees"},
    {"CAL_ACC#_ID", Kind::kWhole},
    {"CAL_GYRO#_ID", Kind::kWhole},
    {"CAL_MAG#_ID", Kind::kWhole},
    {"CAL_MAG#_@COMP", Kind::kRange, -1000, 1000, "a power compensation, G or G/kA"},
    {"CAL_MAG_COMP_TYP", Kind::kWhole},
    {"TC_A_ENABLE", Kind::kWhole},
    {"INS_ACC?OFFS_@", Kind::kRange, -kAccelOffsetMax_mps2, kAccelOffsetMax_mps2, "an accelerometer offset, m/s^2"},
    {"INS_GYR?OFFS_@", Kind::kRange, -10, 10, "a gyro offset, rad/s"},
    {"INS_ACC?SCAL_@", Kind::kScale, 0.1, 10, "a scale"},
    {"COMPASS_OFS?_@", Kind::kRange, -20000, 20000, "a compass offset, mGauss"},
    {"COMPASS_DIA?_@", Kind::kScale, 0.1, 10, "a soft-iron diagonal"},
    {"COMPASS_ODI?_@", Kind::kRange, -5, 5, "an off-diagonal term"},
    {"COMPASS_SCALE?", Kind::kRange, 0, 10, "a compass scale"},
    {"AHRS_ORIENTATION", Kind::kRotation},
    {"COMPASS_ORIENT?", Kind::kRotation},
    {"COMPASS_EXTERNAL", Kind::kWhole},
    {"COMPASS_EXTERN#", Kind::kWhole},
    {"COMPASS_MOTCT", Kind::kWhole},
    {"COMPASS_MOT?_@", Kind::kRange, -10000, 10000, "a motor compensation, mGauss per A or at full throttle"},
    {"INS_TCAL#_ENABLE", Kind::kWhole},
    {"INS_ACC?_ID", Kind::kWhole},
    {"COMPASS_DEV_ID?", Kind::kWhole},
};

// Empty when `e` is a value its firmware could hold, otherwise why not.
std::string implausible(const ParamEntry& e) {
  for (const Rule& r : kRules) {
    if (!matches(r.pattern, e.name)) continue;
    const double v = e.value;
    switch (r.kind) {
      case Kind::kRange:
        if (v < r.lo || v > r.hi) return fmt::format("{:g} is absurd for {} (expected {:g} .. {:g})", v, r.what, r.lo, r.hi);
        return {};
      case Kind::kScale:
        if (v != 0 && (v < r.lo || v > r.hi))
          return fmt::format("{:g} is absurd for {} (expected {:g} .. {:g}, or 0 for not calibrated)", v, r.what, r.lo, r.hi);
        return {};
      case Kind::kRotation:
        if (v != std::floor(v)) return fmt::format("{:g} is not a rotation code: those are whole numbers", v);
        if (v < -1 || v > 255) return fmt::format("{:g} is not a rotation code (-1 .. 255)", v);
        return {};
      case Kind::kWhole:
        if (v != std::floor(v) || std::abs(v) > 4294967295.0) return fmt::format("{:g} is not a whole number, as this parameter is", v);
        return {};
    }
  }
  return {};
}

std::string vehicle_list(const std::vector<int>& ids) {
  std::string l;
  for (std::size_t i = 0; i < ids.size(); ++i) l += (i == 0 ? "" : i + 1 == ids.size() ? " and " : ", ") + std::to_string(ids[i]);
  return l;
}

}  // namespace

Expected<DecalParams> check_decal_params(const ParamFile& file, int sysid) {
  DecalParams d;
  d.origin = file.origin;
  auto at = [&](const ParamEntry& e) { return fmt::format("{}:{}: ", file.origin, e.line); };
  if (sysid >= 0 && file.vehicles.empty())
    return make_error(ErrorCode::kInvalidArgument, fmt::format("{} names no vehicle (it is not a QGroundControl .params file), "
                                                               "so there is no vehicle {} to choose", file.origin, sysid));
  if (sysid < 0 && file.vehicles.size() > 1)
    return make_error(ErrorCode::kInvalidArgument, fmt::format("{} holds the parameters of vehicles {}: choose one with "
                                                               "--decal-sysid N", file.origin, vehicle_list(file.vehicles)));
  if (sysid >= 0 && std::find(file.vehicles.begin(), file.vehicles.end(), sysid) == file.vehicles.end())
    return make_error(ErrorCode::kInvalidArgument, fmt::format("{} holds no parameters of vehicle {} (it holds vehicle{} {})",
                                                               file.origin, sysid, file.vehicles.size() == 1 ? "" : "s",
                                                               vehicle_list(file.vehicles)));
  d.vehicle = sysid >= 0 ? sysid : file.vehicles.empty() ? -1 : file.vehicles.front();
  for (const ParamEntry& e : file.entries) {
    if (e.vehicle != d.vehicle) continue;
    if (std::string why = implausible(e); !why.empty()) return make_error(ErrorCode::kFormat, at(e) + e.name + " = " + why);
    const auto [it, fresh] = d.params.emplace(e.name, e.value);
    if (fresh) {
      d.lines[e.name] = e.line;
      continue;
    }
    const std::size_t first = d.lines[e.name];
    if (it->second != e.value)
      return make_error(ErrorCode::kFormat, fmt::format("{}{} = {:.9g} contradicts line {} ({:.9g}); keep one of them", at(e), e.name,
                                                        e.value, first, it->second));
    d.warnings.push_back(fmt::format("{}{} repeats line {} with the same value", at(e), e.name, first));
  }
  bool px4 = false, ap = false;
  for (const auto& [k, v] : d.params) {
    px4 = px4 || k.rfind("CAL_ACC", 0) == 0 || k.rfind("CAL_MAG", 0) == 0;
    ap = ap || k.rfind("INS_ACC", 0) == 0 || k.rfind("COMPASS_", 0) == 0;
  }
  if (px4) d.firmwares.push_back(Firmware::kPx4);
  if (ap) d.firmwares.push_back(Firmware::kArduPilot);
  return d;
}

Expected<DecalParams> load_decal_params(const std::string& path, int sysid) {
  auto text = read_text_file(path);
  if (!text) return make_error(ErrorCode::kIo, text.error().message + " (parameter file)");
  auto f = parse_param_file(*text, path);
  if (!f) return f.error();
  return check_decal_params(*f, sysid);
}

}  // namespace imucal
