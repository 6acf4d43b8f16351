#pragma once
/// @file gyro_report.hpp
/// What a gyroscope calibration found: each rotation between holds, and what they determine.

#include <cstdint>
#include <string>
#include <vector>

#include "imucal/types.hpp"

namespace imucal {

/// One rotation between two holds: the gravity direction the accelerometer measured at its
/// end, and where the integrated gyro puts the one from its start.
struct GyroTransition {
  std::int64_t t_from_us = 0, t_to_us = 0;   ///< end of the first hold, start of the next
  double rotation_deg = 0;                    ///< angle turned (integrated, calibrated)
  Vec3 axis = Vec3::UnitX();                  ///< mean rotation axis, gyro frame
  Vec3 measured = Vec3::Zero();               ///< gravity direction in the second hold (unit)
  Vec3 predicted_before = Vec3::Zero();       ///< from the first hold, with the initial guess
  Vec3 predicted_after = Vec3::Zero();        ///< ... with the fitted calibration
  double error_before_deg = 0, error_after_deg = 0;
};

/// What the recording's rotations determine.
struct GyroObservability {
  Vec3 rotation_deg_per_axis = Vec3::Zero();  ///< total |rotation| about x, y, z (gyro frame)
  std::vector<std::string> determined;        ///< parameter names the rotations determine
  std::vector<std::string> undetermined;      ///< ... and those they do not (held at the guess)
  double condition = 0;                       ///< of the information matrix, scaled
};

struct GyroReport {
  std::vector<GyroTransition> transitions;
  GyroObservability observability;
  double bias_spread = 0;  ///< RMS of the holds' mean rates about the bias, raw units (drift)
};

}  // namespace imucal
