#pragma once
/// @file static_detector.hpp
/// Finds the periods where the sensor was held still (the course's "feature points").

#include <span>
#include <string>
#include <vector>

#include "imucal/export.hpp"
#include "imucal/types.hpp"

namespace imucal {

/// Options of detect_static(). Thresholds adapt to the recording's own noise floor.
struct StaticOptions {
  double window_s = 1.0;        ///< sliding-window length for the variance test, s
  double min_hold_s = 1.0;      ///< shortest hold that becomes a feature point, s
  /// A window is still when its accelerometer variance is below this many times the noise
  /// floor (the k-th smallest window variance, k = min(5 % of windows, 3 s worth)).
  double variance_factor = 6.0;
  /// Largest rotation allowed across one hold (angle between the means of its first and last
  /// quarter), degrees; guards against slow tumbles that have a low variance.
  double max_drift_deg = 0.5;
  /// With a gyro: a window is still only when its mean rate is within this many noise sigmas
  /// of the gyro bias (estimated from the stillest windows).
  double gyro_sigma_factor = 6.0;
  IMUCAL_EXPORT bool is_valid(std::string* why) const;
};

/// One still period of one sensor.
struct StaticInterval {
  std::size_t first = 0;       ///< index of the first sample (into the accel span)
  std::size_t last = 0;        ///< index of the last sample (inclusive)
  std::int64_t t_begin_us = 0; ///< time of the first sample, µs
  std::int64_t t_end_us = 0;   ///< time of the last sample, µs
};

/// Diagnostics of a detection, for reports and for tuning.
struct StaticDetection {
  std::vector<StaticInterval> intervals;
  double noise_floor = 0;        ///< accel window variance at the floor, (unit)²
  double threshold = 0;          ///< variance threshold used, (unit)²
  std::size_t window_samples = 0;
  std::size_t rejected_short = 0;  ///< still runs shorter than min_hold_s
  std::size_t rejected_drift = 0;  ///< still runs that rotated (slow tumble)
  std::size_t rejected_gyro = 0;   ///< still runs where the gyro saw rotation
};

/// Detects still periods in accelerometer samples (time-ordered, one sensor), optionally
/// helped by gyro samples of the same recording (matched by time; may be empty).
IMUCAL_EXPORT StaticDetection detect_static(std::span<const Sample> accel,
                                            std::span<const Sample> gyro,
                                            const StaticOptions& options = {});

}  // namespace imucal
