// The log's own magnetometer calibration (log_calibration.hpp).

#include "pipeline/log_calibration.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <Eigen/SVD>
#include <fmt/format.h>

#include "imucal/device_slot.hpp"
#include "imucal/firmware_params.hpp"
#include "pipeline/combine_match.hpp"

namespace imucal::detail {

namespace {

// PX4's sensor_mag as the reader gives it (not a calibrated stream).
bool px4_sensor_mag(const Recording& rec, SensorId id) {
  if (rec.firmware_kind() != Firmware::kPx4) return false;
  auto it = rec.info.find(stream_key(id));
  return it != rec.info.end() && !it->second.calibrated;
}

// PX4 1.12 or later: sensor_mag raw, in the compass's own axes, before CAL_MAGn_* and the
// rotation (the sensors module applies both). Before, the driver applied the offsets and scales.
bool px4_since_1_12(const Recording& rec) {
  auto v = rec.log_info.find("version");
  int major = 0, minor = 0;
  if (v == rec.log_info.end() || std::sscanf(v->second.c_str(), "%d.%d", &major, &minor) != 2) return false;
  return major > 1 || (major == 1 && minor >= 12);
}

std::string px4_version_text(const Recording& rec) {
  auto v = rec.log_info.find("version");
  return v == rec.log_info.end() || v->second.empty() ? std::string("a PX4 log without a version") : "PX4 " + v->second;
}

// The PX4 calibration slot of a raw sensor_mag: the one holding its device id; a stream without
// a device id: its instance; -1: its id is in no CAL_MAGn_ID (PX4 keeps no calibration for it).
int px4_slot(const Recording& rec, SensorId id) {
  const std::uint32_t dev = compass_device_id(rec, id);
  if (dev == 0) return id.instance;
  return slot_of_device(rec.params, Firmware::kPx4, SensorKind::kMag, dev);
}

// logged = M·(raw + u·c_raw + b) + u·c_logged, as k after M.
LogMagCalibration of_firmware(const FirmwareCalibration& fc) {
  return {fc.forward, fc.comp_logged_per_unit + fc.forward.M * fc.comp_raw_per_unit, fc.comp_source};
}

// PX4's CAL_MAGn_* of a raw sensor_mag's slot (1.12 or later).
std::optional<FirmwareCalibration> px4_raw_calibration(const Recording& rec, SensorId id) {
  if (!px4_sensor_mag(rec, id) || !px4_since_1_12(rec)) return std::nullopt;
  const int slot = px4_slot(rec, id);
  if (slot < 0) return std::nullopt;
  auto fc = firmware_calibration(rec.params, SensorId{SensorKind::kMag, slot});
  if (!fc || fc->firmware != Firmware::kPx4 || !fc->forward.M.allFinite() || !fc->forward.b.allFinite()) return std::nullopt;
  return *fc;
}

bool near_identity(const Mat3& R) { return (R - Mat3::Identity()).cwiseAbs().maxCoeff() < 1e-6; }

// The frame of PX4's raw sensor_mag from its slot's parameters, or why it is not known.
Expected<SensorFrame> px4_raw_frame(const Recording& rec, SensorId id) {
  const int slot = px4_slot(rec, id);
  // No slot: PX4 turns an internal compass by the board's rotation and an external one not at
  // all; only when the board is not turned do both agree.
  auto f = px4_sensor_frame(rec.params, SensorId{SensorKind::kMag, slot >= 0 ? slot : 1000});
  if (!f) return make_error(f.error().code, "its rotation: " + f.error().message);
  if (near_identity(f->body_from_raw)) return SensorFrame{};
  if (slot < 0)
    return make_error(ErrorCode::kUnsupported,
                      fmt::format("its device id {} is in no CAL_MAGn_ID: PX4 keeps no calibration for it and turns it by the board's "
                                  "rotation ({}) if it is internal, not at all if external; the log does not say which",
                                  compass_device_id(rec, id), f->source));
  if (!px4_since_1_12(rec))
    return make_error(ErrorCode::kUnsupported,
                      fmt::format("{}: before 1.12 the driver calibrated sensor_mag and the rotation ({}) applied after it differed "
                                  "between versions; its axes are not known well enough for the flight fit",
                                  px4_version_text(rec), f->source));
  return *f;
}

}  // namespace

std::optional<std::string> px4_precalibrated_note(const Recording& rec, SensorId id) {
  if (!px4_sensor_mag(rec, id) || px4_since_1_12(rec) || rec.log_info.find("version") == rec.log_info.end()) return std::nullopt;
  return px4_version_text(rec) + " calibrated sensor_mag in the driver (CAL_MAGn offsets and scales already applied): this calibration "
                                 "is the remainder on top of the vehicle's, not one to write in its place";
}

Expected<SensorFrame> raw_frame(const PipelineRun& run, SensorId id) {
  SensorFrame f;
  const Recording& rec = run.recording;
  Mat3 R = Mat3::Identity();
  if (const FirmwareCalibration* fc = run.decal_of(id)) {
    if (!fc->forward.M.allFinite()) return f;
    // logged = R·S·(raw + b) (PX4) or S·R·(raw + b) (ArduPilot), S symmetric positive: R is the
    // polar factor U·Vᵀ of M either way.
    const Eigen::JacobiSVD<Mat3> svd(fc->forward.M, Eigen::ComputeFullU | Eigen::ComputeFullV);
    R = svd.matrixU() * svd.matrixV().transpose();
    if (R.determinant() < 0)
      return make_error(ErrorCode::kUnsupported, "the log's calibration mirrors the compass's axes (its matrix has a negative "
                                                 "determinant): no rotation turns it into the body frame");
    f.source = fc->rotation_source;
  } else if (px4_sensor_mag(rec, id)) {
    auto p = px4_raw_frame(rec, id);
    if (!p) return p.error();
    R = p->body_from_raw, f.source = p->source;
  } else {
    return f;  // a calibrated stream as logged, ArduPilot's MAG (the reader's raw): the body frame
  }
  // A soft iron alone, or a trim too small to matter (PX4 SITL's SENS_BOARD_X_OFF 1e-6 deg).
  if (near_identity(R)) return SensorFrame{};
  // The rotation codes' 0 and ±1 exactly (the SVD leaves 1e-16s).
  f.body_from_raw = R.unaryExpr([](double v) {
    for (double exact : {0.0, 1.0, -1.0})
      if (std::abs(v - exact) < 1e-12) return exact;
    return v;
  });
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
