// The log's own magnetometer calibration (log_calibration.hpp).

#include "pipeline/log_calibration.hpp"

#include <cmath>

namespace imucal::detail {

std::optional<LogMagCalibration> log_mag_calibration(const PipelineRun& run, SensorId id) {
  if (const FirmwareCalibration* fc = run.decal_of(id)) {
    // logged = M·(raw + u·c_raw + b) + u·c_logged.
    LogMagCalibration c{fc->forward, fc->comp_logged_per_unit + fc->forward.M * fc->comp_raw_per_unit, fc->comp_source};
    return c;
  }
  const Recording& rec = run.recording;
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
