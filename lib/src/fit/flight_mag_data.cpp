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

std::vector<CurrentSample> interference_input(std::span<const CurrentSample> current, std::span<const ThrottleSample> throttle,
                                              std::string* source) {
  // A current that never changes (a sensor logging 0 A, a bench supply) determines nothing: the
  // throttle, when logged, carries the load instead.
  double lo = INFINITY, hi = -INFINITY;
  for (const CurrentSample& c : current)
    if (std::isfinite(c.current_a)) lo = std::min(lo, c.current_a), hi = std::max(hi, c.current_a);
  const bool current_varies = hi - lo > 0.5;
  std::vector<CurrentSample> u;
  if (!current.empty() && (current_varies || throttle.empty())) {
    *source = "current";
    return {current.begin(), current.end()};
  }
  for (const ThrottleSample& t : throttle)
    if (std::isfinite(t.throttle)) u.push_back({t.t_us, t.throttle});
  *source = u.empty() ? "" : "throttle";
  return u;
}

}  // namespace imucal

namespace imucal::detail {

namespace {

// The samples a track skips: non-finite or degenerate quaternions.
bool usable(const AttitudeSample& a) {
  const Eigen::Quaterniond& q = a.body_to_ned;
  if (!q.coeffs().allFinite()) return false;
  return q.squaredNorm() > 0.2501 || q.norm() >= 0.5;  // the sqrt only near the limit
}

}  // namespace

AttitudeTrack::AttitudeTrack(std::span<const AttitudeSample> att) {
  // Quaternions are normalized where looked up (two per lookup), not here: a clean stream, the
  // usual case, is then used where it lies, with no copy.
  std::size_t n = 0;
  while (n < att.size() && usable(att[n]) && (n == 0 || static_cast<double>(att[n].t_us) > static_cast<double>(att[n - 1].t_us))) ++n;
  if (n == att.size()) {
    s_ = att;
    return;
  }
  own_.reserve(att.size());
  own_.assign(att.begin(), att.begin() + static_cast<std::ptrdiff_t>(n));
  for (std::size_t i = n; i < att.size(); ++i) {
    const AttitudeSample& a = att[i];
    if (!own_.empty() && static_cast<double>(a.t_us) <= static_cast<double>(own_.back().t_us)) continue;
    if (usable(a)) own_.push_back(a);
  }
  s_ = own_;
}

std::size_t AttitudeTrack::interval(double t_us) const {
  auto it = std::upper_bound(s_.begin(), s_.end(), t_us, [](double t, const AttitudeSample& a) { return t < static_cast<double>(a.t_us); });
  const std::size_t i = static_cast<std::size_t>(it - s_.begin());
  return std::clamp<std::size_t>(i == 0 ? 0 : i - 1, 0, s_.size() - 2);
}

// interval(t_us), walking on from *hint when that is at or before t_us (a pass in time order).
std::size_t AttitudeTrack::walk(double t_us, std::size_t* hint) const {
  const std::size_t last = s_.size() - 2;
  std::size_t i = *hint;
  if (i > last || t(i) > t_us) {
    i = interval(t_us);
  } else {
    for (int k = 0; k < 64 && i < last && t(i + 1) <= t_us; ++k) ++i;
    if (i < last && t(i + 1) <= t_us) i = interval(t_us);
  }
  *hint = i;
  return i;
}

Eigen::Quaterniond AttitudeTrack::slerp(std::size_t i, double t_us) const {
  const double f = std::clamp((t_us - t(i)) / (t(i + 1) - t(i)), 0.0, 1.0);
  return s_[i].body_to_ned.normalized().slerp(f, s_[i + 1].body_to_ned.normalized());
}

Eigen::Quaterniond AttitudeTrack::at(double t_us) const { return slerp(interval(t_us), t_us); }

Eigen::Quaterniond AttitudeTrack::at(double t_us, std::size_t* hint) const { return slerp(walk(t_us, hint), t_us); }

double AttitudeTrack::max_rate_rad_s(double t0_us, double t1_us, std::size_t* hint) const {
  // A flight's every reading asks about a few intervals: their rates are worked out once.
  if (rate_rad_s_.empty()) {
    rate_rad_s_.resize(s_.size() - 1);
    Eigen::Quaterniond q0 = s_[0].body_to_ned.normalized();
    for (std::size_t i = 0; i + 1 < s_.size(); ++i) {
      const Eigen::Quaterniond q1 = s_[i + 1].body_to_ned.normalized();
      rate_rad_s_[i] = q0.angularDistance(q1) / ((t(i + 1) - t(i)) * 1e-6);
      q0 = q1;
    }
  }
  const std::size_t last = s_.size() - 2;
  std::size_t local = 0;
  std::size_t i = walk(t0_us, hint ? hint : &local);
  double r = 0;
  for (; i <= last; ++i) {
    r = std::max(r, rate_rad_s_[i]);
    if (t(i + 1) > t1_us) break;
  }
  return r;
}

namespace {

double interpolate(std::span<const CurrentSample> cur, std::size_t next, double t_us) {
  if (next == 0) return cur.front().current_a;
  if (next == cur.size()) return cur.back().current_a;
  const CurrentSample& b = cur[next];
  const CurrentSample& a = cur[next - 1];
  const double span = static_cast<double>(b.t_us - a.t_us);
  const double f = span > 0 ? (t_us - static_cast<double>(a.t_us)) / span : 0.0;
  return a.current_a + f * (b.current_a - a.current_a);
}

std::size_t first_at_or_after(std::span<const CurrentSample> cur, double t_us) {
  return static_cast<std::size_t>(std::lower_bound(cur.begin(), cur.end(), t_us, [](const CurrentSample& c, double t) {
                                    return static_cast<double>(c.t_us) < t;
                                  }) -
                                  cur.begin());
}

}  // namespace

double current_at(std::span<const CurrentSample> cur, double t_us) {
  if (cur.empty()) return 0;
  return interpolate(cur, first_at_or_after(cur, t_us), t_us);
}

double LoadCursor::at(double t_us) {
  if (cur_.empty()) return 0;
  std::size_t j = next_;
  if (j > cur_.size() || (j > 0 && static_cast<double>(cur_[j - 1].t_us) >= t_us)) {
    j = first_at_or_after(cur_, t_us);  // time went back
  } else {
    int steps = 0;
    while (j < cur_.size() && static_cast<double>(cur_[j].t_us) < t_us && ++steps < 64) ++j;
    if (j < cur_.size() && static_cast<double>(cur_[j].t_us) < t_us) j = first_at_or_after(cur_, t_us);
  }
  next_ = j;
  return interpolate(cur_, j, t_us);
}

std::vector<std::size_t> flight_selection(const FlightMagInput& in, const AttitudeTrack& track, const FlightMagOptions& o,
                                          FlightMagResult* result) {
  std::vector<std::size_t> idx;
  const double margin_us = o.fit_lag ? o.max_lag_s * 1e6 : 0.0;
  const double lo = track.first_us() + margin_us, hi = track.last_us() - margin_us;
  std::size_t hint = 0;
  for (std::size_t i = 0; i < in.mag.size(); ++i) {
    const double t = static_cast<double>(in.mag[i].t_us);
    if (t < lo || t > hi || !in.mag[i].value.allFinite()) {
      ++result->dropped_no_attitude;
      continue;
    }
    // The rate around the reading, over the lag search's window, so no lag sees a fast turn.
    if (track.max_rate_rad_s(t - margin_us, t + margin_us, &hint) > o.max_rate_rad_s) {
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
