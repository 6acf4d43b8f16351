#pragma once
/// @file gyro_calibrate.hpp
/// The gyroscope from a hand-held recording, the way imu_tk does it (Tedaldi, Pretto,
/// Menegatti, ICRA 2014): the bias from the holds; scale and misalignment chosen so that the
/// calibrated gyro, integrated (RK4 on the quaternion) between consecutive holds, turns the
/// gravity direction measured in one hold into the one measured in the next.

#include <optional>
#include <span>
#include <string>
#include <vector>

#include "imucal/calibrate.hpp"
#include "imucal/export.hpp"
#include "imucal/registry.hpp"
#include "imucal/static_detector.hpp"

namespace imucal {

struct GyroTaskOptions {
  std::string model = "gyro_misalign";
  /// Transitions that turn the gravity direction by less than this carry no scale information
  /// and are not used, degrees.
  double min_rotation_deg = 10;
  /// Transitions longer than this are not used (integration drift), s.
  double max_transition_s = 30;
  int max_iterations = 100;
  IMUCAL_EXPORT bool is_valid(std::string* why) const;
};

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

/// Calibrates the gyroscope. `holds` are the accelerometer's still intervals (indices into
/// `accel`), `accel_cal` maps raw accelerometer readings to a gravity direction (its fitted
/// calibration; identity for calibrated data). Gyro samples are matched by time.
IMUCAL_EXPORT Expected<SensorResult> calibrate_gyro(const Registry& registry, std::span<const Sample> accel,
                                                    std::span<const Sample> gyro,
                                                    std::span<const StaticInterval> holds, const Affine& accel_cal,
                                                    const GyroTaskOptions& options, GyroReport* report);

}  // namespace imucal
