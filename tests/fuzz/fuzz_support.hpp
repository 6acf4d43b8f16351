#pragma once
// Shared by the fuzz harnesses.
#include <cstddef>

#include "imucal/imucal.hpp"

namespace imucal::fuzz {

/// Solver iterations in the harnesses: degenerate inputs otherwise run to the default 200 under
/// ASan; the loop is the same with fewer.
constexpr int kMaxIterations = 25;

/// Builds every firmware calibration `params` describes (accel and mag, instances 0–3) and
/// undoes it on one reading, as the batch tool would; returns how many were built.
inline std::size_t undo_firmware_calibrations(const ParamSet& params) {
  std::size_t built = 0;
  for (const auto kind : {SensorKind::kAccel, SensorKind::kMag})
    for (int instance = 0; instance < 4; ++instance)
      if (auto cal = firmware_calibration(params, SensorId{kind, instance})) {
        (void)cal->to_raw(Vec3(0.1, -9.8, 0.3));
        ++built;
      }
  return built;
}

}  // namespace imucal::fuzz
