#pragma once
/// @file gyro_calibrate.hpp
/// The gyroscope from a hand-held recording, the way imu_tk does it (Tedaldi, Pretto,
/// Menegatti, ICRA 2014): the bias from the holds; scale and misalignment chosen so that the
/// calibrated gyro, integrated (RK4 on the quaternion) between consecutive holds, turns the
/// gravity direction measured in one hold into the one measured in the next.

#include <cstdint>
#include <optional>
#include <utility>
#include <span>
#include <string>
#include <vector>

#include "imucal/calibrate.hpp"
#include "imucal/gyro_report.hpp"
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

/// Calibrates the gyroscope. `holds` are the accelerometer's still intervals (indices into
/// `accel`), `accel_cal` maps raw accelerometer readings to a gravity direction (its fitted
/// calibration; identity for calibrated data). Gyro samples are matched by time.
IMUCAL_EXPORT Expected<SensorResult> calibrate_gyro(const Registry& registry, std::span<const Sample> accel,
                                                    std::span<const Sample> gyro,
                                                    std::span<const StaticInterval> holds, const Affine& accel_cal,
                                                    const GyroTaskOptions& options, GyroReport* report);

/// The gyroscope's bias alone from still holds (spans in the samples' µs; `undo` takes the
/// firmware's calibration off first, may be null): model "gyro_bias", calibrated = raw + b with
/// b the negated mean rate over the holds, sigma from the spread of the holds' means.
IMUCAL_EXPORT Expected<SensorResult> gyro_bias_from_holds(std::span<const Sample> gyro,
                                                          std::span<const std::pair<std::int64_t, std::int64_t>> holds_us,
                                                          const FirmwareCalibration* undo);

}  // namespace imucal
