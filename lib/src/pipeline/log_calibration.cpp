// The log's own magnetometer calibration (log_calibration.hpp).

#include "pipeline/log_calibration.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <Eigen/SVD>
#include <fmt/format.h>

#include "imucal/compass_check.hpp"
#include "imucal/device_slot.hpp"
#include "imucal/firmware_params.hpp"
#include "pipeline/combine_match.hpp"

namespace imucal::detail {

namespace {

double param_or(const ParamSet& p, const std::string& n, double dflt) {
  auto it = p.find(n);
  return it == p.end() || !std::isfinite(it->second) ? dflt : it->second;
}

// The PX4 calibration slot of a magnetometer stream: the one holding its device id, else its
// instance (as the exports take it).
int px4_slot(const Recording& rec, SensorId id) {
  return calibrated_slot(rec.params, Firmware::kPx4, SensorKind::kMag, compass_device_id(rec, id), id.instance);
}

// logged = M·(raw + u·c_raw + b) + u·c_logged, as k after M.
LogMagCalibration of_firmware(const FirmwareCalibration& fc) {
  return {fc.forward, fc.comp_logged_per_unit + fc.forward.M * fc.comp_raw_per_unit, fc.comp_source};
}

std::string rotation_text(long code) {
  const SensorRotation* r = ardupilot_rotation(static_cast<int>(code));
  return r ? fmt::format("{} ({})", code, r->name) : std::to_string(code);
}

// Which parameters turn the compass: "PX4 CAL_MAG1_ROT = 4 (ROTATION_YAW_180)".
std::string frame_source(const Recording& rec, SensorId id, Firmware fw) {
  const ParamSet& p = rec.params;
  if (fw == Firmware::kPx4) {
    const int slot = px4_slot(rec, id);
    const std::string rot = "CAL_MAG" + std::to_string(slot) + "_ROT";
    const long r = std::lround(param_or(p, rot, -1));
    std::string s = r >= 0 ? fmt::format("PX4 {} = {}", rot, rotation_text(r))
                           : fmt::format("PX4 {} = -1 (internal): SENS_BOARD_ROT = {}", rot, rotation_text(std::lround(param_or(p, "SENS_BOARD_ROT", 0))));
    const double x = param_or(p, "SENS_BOARD_X_OFF", 0), y = param_or(p, "SENS_BOARD_Y_OFF", 0), z = param_or(p, "SENS_BOARD_Z_OFF", 0);
    if (x != 0 || y != 0 || z != 0) s += fmt::format(", SENS_BOARD_X/Y/Z_OFF = {:g}, {:g}, {:g} deg", x, y, z);
    return s;
  }
  const std::string n = id.instance == 0 ? "" : std::to_string(id.instance + 1);
  const bool external = param_or(p, id.instance == 0 ? "COMPASS_EXTERNAL" : "COMPASS_EXTERN" + n, 0) != 0;
  if (external) return fmt::format("ArduPilot COMPASS_ORIENT{} = {}", n, rotation_text(std::lround(param_or(p, "COMPASS_ORIENT" + n, 0))));
  return fmt::format("ArduPilot AHRS_ORIENTATION = {} (internal compass)", rotation_text(std::lround(param_or(p, "AHRS_ORIENTATION", 0))));
}

// A raw sensor_mag of PX4 1.12 or later: its readings in the compass's own axes, before
// CAL_MAGn_* and the rotation. Earlier versions calibrated it in the driver (PX4 1.11's
// sensor_mag and vehicle_magnetometer agree), so nothing is known of its frame.
bool px4_raw_stream(const Recording& rec, SensorId id) {
  if (rec.firmware_kind() != Firmware::kPx4) return false;
  auto it = rec.info.find(stream_key(id));
  if (it == rec.info.end() || it->second.calibrated) return false;
  auto v = rec.log_info.find("version");
  int major = 0, minor = 0;
  if (v == rec.log_info.end() || std::sscanf(v->second.c_str(), "%d.%d", &major, &minor) != 2) return false;
  return major > 1 || (major == 1 && minor >= 12);
}

// PX4's CAL_MAGn_* of a raw sensor_mag's slot.
std::optional<FirmwareCalibration> px4_raw_calibration(const Recording& rec, SensorId id) {
  if (!px4_raw_stream(rec, id)) return std::nullopt;
  const int slot = px4_slot(rec, id);
  if (slot < 0) return std::nullopt;
  auto fc = firmware_calibration(rec.params, SensorId{SensorKind::kMag, slot});
  if (!fc || fc->firmware != Firmware::kPx4 || !fc->forward.M.allFinite() || !fc->forward.b.allFinite()) return std::nullopt;
  return *fc;
}

}  // namespace

Expected<SensorFrame> raw_frame(const PipelineRun& run, SensorId id) {
  SensorFrame f;
  const Recording& rec = run.recording;
  Mat3 R = Mat3::Identity();
  std::optional<Firmware> fw;
  if (const FirmwareCalibration* fc = run.decal_of(id)) {
    if (!fc->forward.M.allFinite()) return f;
    // logged = R·S·(raw + b) (PX4) or S·R·(raw + b) (ArduPilot), S symmetric positive: R is the
    // polar factor U·Vᵀ of M either way.
    const Eigen::JacobiSVD<Mat3> svd(fc->forward.M, Eigen::ComputeFullU | Eigen::ComputeFullV);
    R = svd.matrixU() * svd.matrixV().transpose();
    fw = fc->firmware;
    if (R.determinant() < 0)
      return make_error(ErrorCode::kUnsupported, "the log's calibration mirrors the compass's axes (its matrix has a negative "
                                                 "determinant): no rotation turns it into the body frame");
  } else if (px4_raw_stream(rec, id)) {
    // PX4's raw sensor_mag: the slot's rotation, whether or not the slot holds offsets.
    const int slot = px4_slot(rec, id);
    if (slot < 0) return f;
    auto r = px4_sensor_rotation(rec.params, SensorId{SensorKind::kMag, slot});
    if (!r) return make_error(r.error().code, "its rotation: " + r.error().message);
    R = *r, fw = Firmware::kPx4;
  } else {
    return f;  // a calibrated stream as logged, ArduPilot's MAG (the reader's raw): the body frame
  }
  // A soft iron alone, or a trim too small to matter (PX4 SITL's SENS_BOARD_X_OFF 1e-6 deg).
  if ((R - Mat3::Identity()).cwiseAbs().maxCoeff() < 1e-6) return f;
  // The rotation codes' 0 and ±1 exactly (the SVD leaves 1e-16s).
  f.body_from_raw = R.unaryExpr([](double v) {
    for (double exact : {0.0, 1.0, -1.0})
      if (std::abs(v - exact) < 1e-12) return exact;
    return v;
  });
  f.source = frame_source(rec, id, *fw);
  return f;
}

std::optional<LogMagCalibration> log_mag_calibration(const PipelineRun& run, SensorId id) {
  if (const FirmwareCalibration* fc = run.decal_of(id)) return of_firmware(*fc);
  const Recording& rec = run.recording;
  if (auto px4 = px4_raw_calibration(rec, id)) return of_firmware(*px4);
  if (rec.firmware_kind() != Firmware::kArduPilot) return std::nullopt;
  // ArduPilot's MAG with its raw recovered by the reader (body frame, COMPASS_ORIENT applied):
  // m = M·(s·(raw + OFS)) + MOT·u, mGauss.
  const std::string sfx = id.instance == 0 ? "" : std::to_string(id.instance + 1);
  auto p = [&](const std::string& n, double dflt) {
    auto it = rec.params.find(n);
    return it == rec.params.end() || !std::isfinite(it->second) ? dflt : it->second;
  };
  if (rec.params.find("COMPASS_OFS" + sfx + "_X") == rec.params.end()) return std::nullopt;
  const Vec3 ofs(p("COMPASS_OFS" + sfx + "_X", 0), p("COMPASS_OFS" + sfx + "_Y", 0), p("COMPASS_OFS" + sfx + "_Z", 0));
  Mat3 M = Mat3::Identity();
  M(0, 0) = p("COMPASS_DIA" + sfx + "_X", 1), M(1, 1) = p("COMPASS_DIA" + sfx + "_Y", 1), M(2, 2) = p("COMPASS_DIA" + sfx + "_Z", 1);
  if (M.diagonal().isZero()) M.diagonal().setOnes();  // ArduPilot treats all-zero as 1
  M(0, 1) = M(1, 0) = p("COMPASS_ODI" + sfx + "_X", 0);
  M(0, 2) = M(2, 0) = p("COMPASS_ODI" + sfx + "_Y", 0);
  M(1, 2) = M(2, 1) = p("COMPASS_ODI" + sfx + "_Z", 0);
  double sc = p("COMPASS_SCALE" + sfx, 0);
  if (!(sc >= 1 / 1.5 && sc <= 1.5)) sc = 1;
  LogMagCalibration c;
  c.affine.M = sc * M;
  c.affine.b = ofs * 1e-3;
  const int motct = static_cast<int>(std::lround(p("COMPASS_MOTCT", 0)));
  if (motct == 1 || motct == 2) {
    const std::string mo = id.instance == 0 ? "COMPASS_MOT" : "COMPASS_MOT" + sfx;
    c.source = motct == 1 ? "throttle" : "current";
    c.per_unit = Vec3(p(mo + "_X", 0), p(mo + "_Y", 0), p(mo + "_Z", 0)) * 1e-3;
  }
  return c;
}

}  // namespace imucal::detail
