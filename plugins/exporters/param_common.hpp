#pragma once
// Shared by the firmware exporters: which calibrations can go to a firmware, and in what units.

#include <cmath>
#include <cstdio>
#include <string>

#include "imucal/calibrate.hpp"
#include "imucal/projection.hpp"

namespace imucal::detail {

inline std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

/// The affine map a firmware should apply to raw SI readings, with calibrated output in SI
/// (m/s², gauss), or why it cannot.
inline Expected<Projection> firmware_form(const SensorResult& s, const ExportOptions& o, const std::string& firmware) {
  const Calibration& c = s.calibration;
  const std::string who = std::string(to_string(c.sensor.kind)) + std::to_string(c.sensor.instance);
  if (c.raw_unit != "m/s^2" && c.raw_unit != "gauss") {
    return make_error(ErrorCode::kUnsupported, who + ": raw data in " + c.raw_unit + " cannot become " + firmware +
                                                   " parameters (they act on m/s^2 / gauss)");
  }
  Affine a = c.affine;
  if (c.sensor.kind == SensorKind::kAccel) {
    if (std::abs(s.target.value - 9.8) > 0.5) {
      return make_error(ErrorCode::kUnsupported, who + ": fitted to |a| = " + num(s.target.value) +
                                                     ", not gravity in m/s^2; refit with the default --gravity to export");
    }
    Projection p = project_diagonal(a);
    if (!p.exact && !o.allow_projection) {
      return make_error(ErrorCode::kUnsupported, who + ": " + firmware + " stores only per-axis accelerometer scales; this " +
                                                     c.model + " result has " + p.what + ". Use --project to accept that");
    }
    return p;
  }
  if (c.normalized) a.M *= c.normalization;  // calibrated magnitude = the raw field, in gauss
  Projection p = project_symmetric(a);
  if (!p.exact && !o.allow_projection) {
    return make_error(ErrorCode::kUnsupported, who + ": " + firmware + " stores a symmetric soft-iron matrix; this " + c.model +
                                                   " result is not symmetric (" + p.what + "). Use --project to accept that");
  }
  return p;
}

}  // namespace imucal::detail
