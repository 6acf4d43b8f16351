// The flight fit's samples: attitude lookups, the fast-rotation filter and the lagged pairs.

#include "fit/flight_mag_data.hpp"

#include <algorithm>
#include <cmath>

namespace imucal {

Eigen::Quaterniond attitude_from_euler_deg(double roll_deg, double pitch_deg, double yaw_deg) {
  constexpr double kDeg = M_PI / 180;
  using Eigen::AngleAxisd;
  return Eigen::Quaterniond(AngleAxisd(yaw_deg * kDeg, Vec3::UnitZ()) * AngleAxisd(pitch_deg * kDeg, Vec3::UnitY()) *
                            AngleAxisd(roll_deg * kDeg, Vec3::UnitX()));
}

}  // namespace imucal

namespace imucal::detail {

AttitudeTrack::AttitudeTrack(std::span<const AttitudeSample> att) {
  for (const AttitudeSample& a : att) {
    if (!t_us_.empty() && static_cast<double>(a.t_us) <= t_us_.back()) continue;
    if (!a.body_to_ned.coeffs().allFinite() || a.body_to_ned.norm() < 0.5) continue;
    t_us_.push_back(static_cast<double>(a.t_us));
    q_.push_back(a.body_to_ned.normalized());
  }
}

std::size_t AttitudeTrack::interval(double t_us) const {
  auto it = std::upper_bound(t_us_.begin(), t_us_.end(), t_us);
  const std::size_t i = static_cast<std::size_t>(it - t_us_.begin());
  return std::clamp<std::size_t>(i == 0 ? 0 : i - 1, 0, t_us_.size() - 2);
}

Eigen::Quaterniond AttitudeTrack::at(double t_us) const {
  const std::size_t i = interval(t_us);
  const double f = std::clamp((t_us - t_us_[i]) / (t_us_[i + 1] - t_us_[i]), 0.0, 1.0);
  return q_[i].slerp(f, q_[i + 1]);
}

double AttitudeTrack::max_rate_rad_s(double t0_us, double t1_us) const {
  double r = 0;
  for (std::size_t i = interval(t0_us), end = interval(t1_us); i <= end; ++i)
    r = std::max(r, q_[i].angularDistance(q_[i + 1]) / ((t_us_[i + 1] - t_us_[i]) * 1e-6));
  return r;
}

double current_at(std::span<const CurrentSample> cur, double t_us) {
  if (cur.empty()) return 0;
  auto it = std::lower_bound(cur.begin(), cur.end(), t_us, [](const CurrentSample& c, double t) { return static_cast<double>(c.t_us) < t; });
  if (it == cur.begin()) return cur.front().current_a;
  if (it == cur.end()) return cur.back().current_a;
  const CurrentSample& b = *it;
  const CurrentSample& a = *(it - 1);
  const double span = static_cast<double>(b.t_us - a.t_us);
  const double f = span > 0 ? (t_us - static_cast<double>(a.t_us)) / span : 0.0;
  return a.current_a + f * (b.current_a - a.current_a);
}

std::vector<std::size_t> flight_selection(const FlightMagInput& in, const AttitudeTrack& track, const FlightMagOptions& o,
                                          FlightMagResult* result) {
  std::vector<std::size_t> idx;
  const double margin_us = o.fit_lag ? o.max_lag_s * 1e6 : 0.0;
  const double lo = track.first_us() + margin_us, hi = track.last_us() - margin_us;
  for (std::size_t i = 0; i < in.mag.size(); ++i) {
    const double t = static_cast<double>(in.mag[i].t_us);
    if (t < lo || t > hi || !in.mag[i].value.allFinite()) {
      ++result->dropped_no_attitude;
      continue;
    }
    // The rate around the reading, over the lag search's window, so no lag sees a fast turn.
    if (track.max_rate_rad_s(t - margin_us, t + margin_us) > o.max_rate_rad_s) {
      ++result->dropped_fast;
      continue;
    }
    idx.push_back(i);
  }
  if (idx.size() > o.max_samples && o.max_samples > 0) {
    std::vector<std::size_t> thin;
    const double step = static_cast<double>(idx.size()) / static_cast<double>(o.max_samples);
    for (std::size_t k = 0; k < o.max_samples; ++k) thin.push_back(idx[static_cast<std::size_t>(static_cast<double>(k) * step)]);
    idx = std::move(thin);
  }
  return idx;
}

std::vector<FlightPoint> flight_points(const FlightMagInput& in, const AttitudeTrack& track, const std::vector<std::size_t>& idx,
                                       double lag_s) {
  std::vector<FlightPoint> pts;
  pts.reserve(idx.size());
  for (std::size_t i : idx) {
    const Sample& s = in.mag[i];
    const double t = static_cast<double>(s.t_us);
    // The reading was taken lag_s before its stamp: attitude and current of that time.
    const double t_meas = t - lag_s * 1e6;
    pts.push_back({s.value, track.at(t_meas).conjugate() * in.field_ned_gauss, current_at(in.current, t_meas)});
  }
  return pts;
}

}  // namespace imucal::detail
