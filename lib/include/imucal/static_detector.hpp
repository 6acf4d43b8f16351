#pragma once
/// @file static_detector.hpp
/// Finds the periods where the sensor was held still (the course's "feature points"): runs of
/// low accelerometer variance, trimmed to their still core by the bias-removed gyro and the
/// accelerometer, split where the reading rotates. The same detector runs over a whole
/// recording (detect_static) and incrementally on a live stream (HoldTracker).

#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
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
  /// With a gyro: the hold's edges are trimmed where the smoothed, bias-removed rate leaves
  /// the hold's own level by more than this many noise sigmas.
  double gyro_sigma_factor = 6.0;
  /// The gyro is low-passed by cascaded boxes of this and 0.8 and 2/3 of it: nulls at 8, 10
  /// and 12 Hz for 0.125 s, where hand tremor is.
  double gyro_smooth_s = 0.125;
  /// A gyro in rad/s (its bias is below 5 rad/s): a sample is still while its low-passed,
  /// bias-removed rate is below this (a hand's slow sway stays under it), degrees/s.
  double gyro_still_dps = 0.6;
  /// A hold whose mean rate differs from the other holds' by more than the still rate (or this
  /// many times the smoothed gyro's noise threshold, if more) is a slow turn, not a hold.
  double gyro_turn_factor = 20.0;
  IMUCAL_EXPORT bool is_valid(std::string* why) const;
};

/// Why one end of a hold is where it is.
enum class HoldEdge {
  kAccelMotion,    ///< the accelerometer's window variance rose (the move began)
  kGyroMotion,     ///< trimmed: the gyro's rate left the hold's level
  kAccelShift,     ///< trimmed: the accelerometer's short mean left the hold's
  kRotation,       ///< split: the reading rotated by more than max_drift_deg
  kRecordingEdge,  ///< the recording (or the data so far) begins or ends here
};
IMUCAL_EXPORT std::string_view to_string(HoldEdge e);

/// One still period of one sensor.
struct StaticInterval {
  std::size_t first = 0;       ///< index of the first sample (into the accel span)
  std::size_t last = 0;        ///< index of the last sample (inclusive)
  std::int64_t t_begin_us = 0; ///< time of the first sample, µs
  std::int64_t t_end_us = 0;   ///< time of the last sample, µs
  std::int64_t run_begin_us = 0, run_end_us = 0;  ///< the low-variance run it was cut from
  HoldEdge begin_cut = HoldEdge::kAccelMotion, end_cut = HoldEdge::kAccelMotion;
};

enum class HoldRejection { kShort, kRotating, kTurning };
IMUCAL_EXPORT std::string_view to_string(HoldRejection r);

/// A low-variance run (or a piece of one) that did not become a hold.
struct RejectedHold {
  std::int64_t t_begin_us = 0, t_end_us = 0;
  HoldRejection reason = HoldRejection::kShort;
  std::string why;  ///< "still for 0.6 s (at least 1.0 s)"
};

/// Diagnostics of a detection, for reports and for tuning.
struct StaticDetection {
  std::vector<StaticInterval> intervals;
  std::vector<RejectedHold> rejected;
  double noise_floor = 0;        ///< accel window variance at the floor, (unit)²
  double threshold = 0;          ///< variance threshold used, (unit)²
  std::size_t window_samples = 0;
  std::size_t rejected_short = 0;  ///< still runs shorter than min_hold_s
  std::size_t rejected_drift = 0;  ///< still runs that rotated (slow tumble)
  std::size_t rejected_gyro = 0;   ///< still runs where the gyro saw a turn
  double gyro_noise_threshold = 0; ///< smoothed-rate noise threshold, gyro units (0: no gyro)
};

/// Detects still periods in accelerometer samples (time-ordered, one sensor), optionally
/// helped by gyro samples of the same recording (matched by time; may be empty).
IMUCAL_EXPORT StaticDetection detect_static(std::span<const Sample> accel,
                                            std::span<const Sample> gyro,
                                            const StaticOptions& options = {});

/// The detector in incremental form, for live streams: call update() with the samples so far
/// (each call's spans extend the previous call's) and read the holds closed so far and the
/// one going on. Work per call is proportional to the new samples and the open run.
class IMUCAL_EXPORT HoldTracker {
 public:
  explicit HoldTracker(StaticOptions options = {});
  ~HoldTracker();
  HoldTracker(HoldTracker&&) noexcept;
  HoldTracker& operator=(HoldTracker&&) noexcept;

  void update(std::span<const Sample> accel, std::span<const Sample> gyro);
  /// The stream ended: the open run is judged as closed.
  void finish(std::span<const Sample> accel, std::span<const Sample> gyro);
  /// Holds closed so far (and the floors in use).
  const StaticDetection& detection() const;
  /// The still core of the run going on at the newest sample, if it is one; its
  /// t_begin_us is when the stillness began.
  const std::optional<StaticInterval>& open_hold() const;

  struct State;

 private:
  friend IMUCAL_EXPORT StaticDetection detect_static(std::span<const Sample>, std::span<const Sample>,
                                                     const StaticOptions&);
  std::unique_ptr<State> s_;
};

}  // namespace imucal
