#pragma once
// The samples of a flight calibration: each magnetometer reading beside the expected field in
// the body frame (the attitude interpolated at the reading's time minus the lag) and the
// battery current then. Internal to the flight fit.

#include <array>
#include <cstdint>
#include <vector>

#include "imucal/flight_mag.hpp"

namespace imucal::detail {

struct FlightPoint {
  Vec3 raw = Vec3::Zero();        ///< gauss, decalibrated
  Vec3 expected = Vec3::Zero();   ///< gauss, in the raw readings' axes (body frame turned back by body_from_raw)
  double current_a = 0;
};

/// The attitude stream ready for lookups (time order, duplicates and invalid samples dropped,
/// quaternions normalized at lookup). A clean stream (the usual case) is looked up where it lies:
/// building the track is one check pass, no copy. It must outlive the track. Not copyable (it
/// may point into itself); movable.
class AttitudeTrack {
 public:
  explicit AttitudeTrack(std::span<const AttitudeSample> att);
  AttitudeTrack(const AttitudeTrack&) = delete;
  AttitudeTrack& operator=(const AttitudeTrack&) = delete;
  AttitudeTrack(AttitudeTrack&&) = default;
  AttitudeTrack& operator=(AttitudeTrack&&) = default;
  bool empty() const { return s_.size() < 2; }
  double first_us() const { return static_cast<double>(s_.front().t_us); }
  double last_us() const { return static_cast<double>(s_.back().t_us); }
  /// Slerp between the two neighbouring samples; t inside [first_us, last_us].
  Eigen::Quaterniond at(double t_us) const;
  /// at() for a pass in time order: `hint` is the interval of the previous, earlier query (start
  /// at 0), so the lookup walks instead of searching. The same values as at().
  Eigen::Quaterniond at(double t_us, std::size_t* hint) const;
  /// The fastest turn rate over the intervals touching [t0, t1], rad/s. `hint` (optional): the
  /// interval found for the previous, earlier query, so a pass in time order walks, not searches.
  double max_rate_rad_s(double t0_us, double t1_us, std::size_t* hint = nullptr) const;
  /// Whether max_rate_rad_s(t0, t1) > rate_rad_s, in constant time for a pass in time order
  /// (`hint`: two intervals kept between calls; start at {0, 0}; null: only build the table, so
  /// threads can share the track afterwards).
  bool faster_than(double t0_us, double t1_us, double rate_rad_s, std::array<std::size_t, 2>* hint) const;

 private:
  std::size_t interval(double t_us) const;
  std::size_t walk(double t_us, std::size_t* hint) const;  // interval(), searched out from *hint
  const std::vector<double>& rates() const;
  Eigen::Quaterniond slerp(std::size_t i, double t_us) const;
  double t(std::size_t i) const { return static_cast<double>(s_[i].t_us); }
  std::span<const AttitudeSample> s_;  // the samples looked up: the input itself when clean, else own_
  std::vector<AttitudeSample> own_;     // the kept samples, when the input had some to drop
  mutable std::vector<double> rate_rad_s_;  // per interval, computed at the first max_rate_rad_s()
  mutable double fast_rate_ = -1;           // the rate fast_before_ counts for
  mutable std::vector<std::uint32_t> fast_before_;  // intervals faster than fast_rate_ before each
};

/// Linear interpolation of the current (held at the ends); 0 when there is none.
double current_at(std::span<const CurrentSample> cur, double t_us);

/// current_at() for a pass over readings in time order: each query walks on from the last one
/// instead of searching (the same values).
class LoadCursor {
 public:
  explicit LoadCursor(std::span<const CurrentSample> cur) : cur_(cur) {}
  double at(double t_us);

 private:
  std::span<const CurrentSample> cur_;
  std::size_t next_ = 0;  // the first sample at or after the last query's time
};

/// The magnetometer samples a flight fit uses: inside the attitude span with room for the lag
/// search, not during fast rotation, evenly thinned to max_samples. Counts go to `result`.
std::vector<std::size_t> flight_selection(const FlightMagInput& in, const AttitudeTrack& track, const FlightMagOptions& o,
                                          FlightMagResult* result);

/// The selected samples with their expected field at `lag_s`.
std::vector<FlightPoint> flight_points(const FlightMagInput& in, const AttitudeTrack& track, const std::vector<std::size_t>& idx,
                                       double lag_s);

/// flight_points() at each of several lags, in one pass (each reading's attitude is looked up for
/// every lag while it is in the cache).
std::vector<std::vector<FlightPoint>> flight_points_at_lags(const FlightMagInput& in, const AttitudeTrack& track,
                                                            const std::vector<std::size_t>& idx, std::span<const double> lags_s);

}  // namespace imucal::detail
