// The firmwares' calibration formulas (docs/models.md, "Undoing the autopilot's calibration") as affine maps, so that
// undoing them is Affine::invert.
#include <cmath>
#include <fmt/format.h>

#include "imucal/compass_check.hpp"
#include "imucal/plugin/numeric.hpp"
#include "imucal/firmware_params.hpp"

namespace imucal {

// In detail/rotations.cpp.
Mat3 euler_deg(double roll, double pitch, double yaw);

namespace {

struct Lookup {
  const ParamSet& p;
  std::vector<std::string>* used;
  bool has(const std::string& k) const { return p.count(k) != 0; }
  double get(const std::string& k, double def) const {
    auto it = p.find(k);
    if (it == p.end()) return def;
    used->push_back(k);
    return it->second;
  }
};

Expected<Mat3> rot(int value) { return rotation_from_enum(value); }

std::string rotation_text(int code) {
  const SensorRotation* r = ardupilot_rotation(code);
  return r ? fmt::format("{} ({})", code, r->name) : std::to_string(code);
}

// Board offsets · Rot(pre + "ROT"), or Rot(SENS_BOARD_ROT) for -1 (an internal sensor), and the
// parameters it comes from.
Expected<SensorFrame> px4_rotation(const Lookup& L, const std::string& pre) {
  const int r = plugin::saturate<int>(L.get(pre + "ROT", -1));
  const int board = plugin::saturate<int>(L.get("SENS_BOARD_ROT", 0));
  auto R = rot(r < 0 ? board : r);
  if (!R) return make_error(R.error().code, (r < 0 ? "SENS_BOARD_ROT: " : pre + "ROT: ") + R.error().message);
  const double x = L.get("SENS_BOARD_X_OFF", 0), y = L.get("SENS_BOARD_Y_OFF", 0), z = L.get("SENS_BOARD_Z_OFF", 0);
  SensorFrame f;
  f.body_from_raw = euler_deg(x, y, z) * *R;
  f.source = r >= 0 ? fmt::format("PX4 {}ROT = {}", pre, rotation_text(r))
                    : fmt::format("PX4 {}ROT = -1 (internal): SENS_BOARD_ROT = {}", pre, rotation_text(board));
  if (x != 0 || y != 0 || z != 0) f.source += fmt::format(", SENS_BOARD_X/Y/Z_OFF = {:g}, {:g}, {:g} deg", x, y, z);
  return f;
}

// ArduPilot's own rotation list (its ROTATION_ROLL_90_PITCH_68_YAW_293 is not PX4's).
Expected<Mat3> ap_rot(int code, const std::string& param) {
  const SensorRotation* r = ardupilot_rotation(code);
  if (!r) return make_error(ErrorCode::kUnsupported, fmt::format("{} = {}: not one of ArduPilot's listed rotations 0..43", param, code));
  Mat3 R = r->matrix();
  for (int i = 0; i < 9; ++i)
    if (std::abs(R.data()[i]) < 1e-12) R.data()[i] = 0;
  return R;
}

Expected<FirmwareCalibration> px4(const ParamSet& params, SensorId id) {
  FirmwareCalibration fc;
  fc.firmware = Firmware::kPx4;
  fc.sensor = id;
  Lookup L{params, &fc.used};
  const char* kind = id.kind == SensorKind::kAccel ? "CAL_ACC" : id.kind == SensorKind::kGyro ? "CAL_GYRO" : "CAL_MAG";
  const std::string pre = kind + std::to_string(id.instance) + "_";
  if (!L.has(pre + "XOFF") && !L.has(pre + "XSCALE")) {
    return make_error(ErrorCode::kNotFound, "no " + pre + "XOFF/" + pre + "XSCALE parameters for " +
                                                std::string(to_string(id.kind)) + std::to_string(id.instance));
  }
  const Vec3 off(L.get(pre + "XOFF", 0), L.get(pre + "YOFF", 0), L.get(pre + "ZOFF", 0));
  Mat3 S = Mat3::Identity();
  S(0, 0) = L.get(pre + "XSCALE", 1);
  S(1, 1) = L.get(pre + "YSCALE", 1);
  S(2, 2) = L.get(pre + "ZSCALE", 1);
  if (id.kind == SensorKind::kMag) {
    S(0, 1) = S(1, 0) = L.get(pre + "XODIAG", 0);
    S(0, 2) = S(2, 0) = L.get(pre + "YODIAG", 0);
    S(1, 2) = S(2, 1) = L.get(pre + "ZODIAG", 0);
    // raw + p·c, p the throttle (1) or battery 0/1's current in kA (2, 3); c in G or G/kA.
    const int comp = plugin::saturate<int>(L.get("CAL_MAG_COMP_TYP", 0));
    const Vec3 c(L.get(pre + "XCOMP", 0), L.get(pre + "YCOMP", 0), L.get(pre + "ZCOMP", 0));
    if (comp == 1 || comp == 2) {
      fc.comp_source = comp == 1 ? "throttle" : "current";
      fc.comp_raw_per_unit = comp == 1 ? c : Vec3(c / 1000.0);
    } else if (comp != 0) {
      fc.warnings.push_back("CAL_MAG_COMP_TYP = " + std::to_string(comp) + " (the second battery's current): power compensation is not undone");
    }
  } else if (id.kind == SensorKind::kAccel && L.get("TC_A_ENABLE", 0) != 0) {
    fc.warnings.push_back("TC_A_ENABLE is set: the thermal offset is not undone");
  } else if (id.kind == SensorKind::kGyro && L.get("TC_G_ENABLE", 0) != 0) {
    fc.warnings.push_back("TC_G_ENABLE is set: the thermal offset is not undone");
  }
  auto R = px4_rotation(L, pre);
  if (!R) return R.error();
  // logged = R·S·(raw − off)  (accel: S diagonal, i.e. (raw − off) ⊙ k).
  fc.forward.M = R->body_from_raw * S;
  fc.rotation_source = R->source;
  fc.forward.b = -off;
  return fc;
}

Expected<FirmwareCalibration> ardupilot(const ParamSet& params, SensorId id) {
  FirmwareCalibration fc;
  fc.firmware = Firmware::kArduPilot;
  fc.sensor = id;
  Lookup L{params, &fc.used};
  if (id.instance < 0 || id.instance > 2)
    return make_error(ErrorCode::kUnsupported, "ArduPilot parameters cover instances 0..2 only");
  const std::string n = id.instance == 0 ? "" : std::to_string(id.instance + 1);
  if (id.kind == SensorKind::kGyro) {
    // logged = Rot(AHRS_ORIENTATION)·(raw − GYROFFS); the gyro has no stored scale.
    const std::string o = id.instance == 0 ? "INS_GYROFFS_" : "INS_GYR" + n + "OFFS_";
    if (!L.has(o + "X")) return make_error(ErrorCode::kNotFound, "no " + o + "X parameters for gyro" + std::to_string(id.instance));
    auto R = ap_rot(plugin::saturate<int>(L.get("AHRS_ORIENTATION", 0)), "AHRS_ORIENTATION");
    if (!R) return R.error();
    fc.forward.M = *R;
    fc.forward.b = -Vec3(L.get(o + "X", 0), L.get(o + "Y", 0), L.get(o + "Z", 0));
    return fc;
  }
  if (id.kind == SensorKind::kAccel) {
    const std::string o = "INS_ACC" + n + "OFFS_", s = "INS_ACC" + n + "SCAL_";
    if (!L.has(o + "X") && !L.has(s + "X"))
      return make_error(ErrorCode::kNotFound, "no " + o + "X/" + s + "X parameters for accel" + std::to_string(id.instance));
    const Vec3 off(L.get(o + "X", 0), L.get(o + "Y", 0), L.get(o + "Z", 0));
    Vec3 k(L.get(s + "X", 1), L.get(s + "Y", 1), L.get(s + "Z", 1));
    if (k.isZero()) {
      fc.warnings.push_back(s + "* are zero (\"not calibrated\"): taken as 1");
      k = Vec3::Ones();
    }
    auto R = ap_rot(plugin::saturate<int>(L.get("AHRS_ORIENTATION", 0)), "AHRS_ORIENTATION");
    if (!R) return R.error();
    // logged = Rot(AHRS_ORIENTATION)·((raw − OFFS) ⊙ SCAL).
    fc.forward.M = *R * k.asDiagonal();
    fc.forward.b = -off;
    return fc;
  }
  const std::string ofs = "COMPASS_OFS" + n + "_", dia = "COMPASS_DIA" + n + "_", odi = "COMPASS_ODI" + n + "_";
  if (!L.has(ofs + "X"))
    return make_error(ErrorCode::kNotFound, "no " + ofs + "X parameters for mag" + std::to_string(id.instance));
  const Vec3 off_mG(L.get(ofs + "X", 0), L.get(ofs + "Y", 0), L.get(ofs + "Z", 0));
  Mat3 M = Mat3::Identity();
  M(0, 0) = L.get(dia + "X", 1);
  M(1, 1) = L.get(dia + "Y", 1);
  M(2, 2) = L.get(dia + "Z", 1);
  if (M.diagonal().isZero()) M.diagonal().setOnes();  // firmware treats all-zero DIA as 1
  M(0, 1) = M(1, 0) = L.get(odi + "X", 0);
  M(0, 2) = M(2, 0) = L.get(odi + "Y", 0);
  M(1, 2) = M(2, 1) = L.get(odi + "Z", 0);
  double s = L.get(id.instance == 0 ? "COMPASS_SCALE" : "COMPASS_SCALE" + n, 0);
  if (!(s >= 1 / 1.5 && s <= 1.5)) s = 1;
  // m = M·(s·(r + OFS)) + MOT·u, u the throttle (MOTCT 1) or the battery current in A (2); mGauss.
  const int motct = plugin::saturate<int>(L.get("COMPASS_MOTCT", 0));
  const std::string mot = "COMPASS_MOT" + n + "_";
  if (motct == 1 || motct == 2) {
    fc.comp_source = motct == 1 ? "throttle" : "current";
    fc.comp_logged_per_unit = Vec3(L.get(mot + "X", 0), L.get(mot + "Y", 0), L.get(mot + "Z", 0)) / 1000.0;
  } else if (motct != 0) {
    fc.warnings.push_back("COMPASS_MOTCT = " + std::to_string(motct) + " (per-motor): motor compensation is not undone");
  }
  const std::string ext = id.instance == 0 ? "COMPASS_EXTERNAL" : "COMPASS_EXTERN" + n;
  const std::string ori = id.instance == 0 ? "COMPASS_ORIENT" : "COMPASS_ORIENT" + n;
  const bool external = L.get(ext, 0) != 0;
  const int code = plugin::saturate<int>(external ? L.get(ori, 0) : L.get("AHRS_ORIENTATION", 0));
  auto R = ap_rot(code, external ? ori : "AHRS_ORIENTATION");
  if (!R) return R.error();
  fc.rotation_source = external ? fmt::format("ArduPilot {} = {}", ori, rotation_text(code))
                                : fmt::format("ArduPilot AHRS_ORIENTATION = {} (internal compass)", rotation_text(code));
  // logged_mG = M·(s·(R·raw_mG + OFS)); in gauss: (s·M·R)·(raw + Rᵀ·OFS/1000).
  fc.forward.M = s * M * *R;
  fc.forward.b = R->transpose() * off_mG / 1000.0;
  return fc;
}

}  // namespace

Expected<SensorFrame> px4_sensor_frame(const ParamSet& params, SensorId sensor) {
  std::vector<std::string> used;
  const char* kind = sensor.kind == SensorKind::kAccel ? "CAL_ACC" : sensor.kind == SensorKind::kGyro ? "CAL_GYRO" : "CAL_MAG";
  return px4_rotation(Lookup{params, &used}, kind + std::to_string(sensor.instance) + "_");
}

Expected<FirmwareCalibration> firmware_calibration(const ParamSet& params, SensorId sensor) {
  bool has_px4 = false, has_ap = false;
  for (const auto& [k, v] : params) {
    (void)v;
    has_px4 = has_px4 || k.rfind("CAL_ACC", 0) == 0 || k.rfind("CAL_MAG", 0) == 0 || k.rfind("CAL_GYRO", 0) == 0;
    has_ap = has_ap || k.rfind("INS_ACC", 0) == 0 || k.rfind("COMPASS_", 0) == 0 || k.rfind("INS_GYR", 0) == 0;
  }
  if (has_px4) {
    auto r = px4(params, sensor);
    if (r || !has_ap) return r;
  }
  if (has_ap) return ardupilot(params, sensor);
  return make_error(ErrorCode::kNotFound,
                    "no PX4 (CAL_ACCn_*, CAL_MAGn_*) or ArduPilot (INS_ACC*, COMPASS_*) calibration "
                    "parameters found");
}

}  // namespace imucal
