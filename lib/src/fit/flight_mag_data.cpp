// The flight fit's samples: attitude lookups, the fast-rotation filter and the lagged pairs.

#include "fit/flight_mag_data.hpp"

#include <algorithm>
#include <bit>
#include <cmath>

#include "detail/parallel.hpp"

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
    for (const CurrentSample& c : current)
      if (std::isfinite(c.current_a)) u.push_back(c);
    if (u.empty()) source->clear();
    return u;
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

// interval(t_us), galloping out from *hint: a pass in time order costs the log of each step,
// not of the track.
std::size_t AttitudeTrack::walk(double t_us, std::size_t* hint) const {
  const std::size_t last = s_.size() - 2;
  std::size_t lo = std::min(*hint, last), hi = lo;
  std::size_t found = 0;
  if (t(lo) <= t_us) {
    for (std::size_t step = 1; hi < last && t(hi + 1) <= t_us; step *= 2) lo = hi + 1, hi = std::min(last, hi + step);
  } else {
    for (std::size_t step = 1; lo > 0 && t(lo) > t_us; step *= 2) hi = lo, lo = lo > step ? lo - step : 0;
  }
  if (t(lo) > t_us) {
    found = 0;  // before the track
  } else if (hi == last || t(hi + 1) > t_us) {
    // t(lo) <= t_us < t(hi + 1) (or hi is the last): the bracket's binary search.
    const auto it = std::upper_bound(s_.begin() + static_cast<std::ptrdiff_t>(lo), s_.begin() + static_cast<std::ptrdiff_t>(hi) + 1, t_us,
                                     [](double x, const AttitudeSample& a) { return x < static_cast<double>(a.t_us); });
    found = std::clamp<std::size_t>(static_cast<std::size_t>(it - s_.begin()) - 1, 0, last);
  }
  *hint = found;
  return found;
}

Eigen::Quaterniond AttitudeTrack::slerp(std::size_t i, double t_us) const {
  const double f = std::clamp((t_us - t(i)) / (t(i + 1) - t(i)), 0.0, 1.0);
  return s_[i].body_to_ned.normalized().slerp(f, s_[i + 1].body_to_ned.normalized());
}

Eigen::Quaterniond AttitudeTrack::at(double t_us) const { return slerp(interval(t_us), t_us); }

Eigen::Quaterniond AttitudeTrack::at(double t_us, std::size_t* hint) const { return slerp(walk(t_us, hint), t_us); }

const std::vector<double>& AttitudeTrack::rates() const {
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
  return rate_rad_s_;
}

bool AttitudeTrack::faster_than(double t0_us, double t1_us, double rate_rad_s, std::array<std::size_t, 2>* hint) const {
  // Compared by bits: a NaN rate is one table too (not a rebuild per call, which threads share).
  if (fast_before_.empty() || std::bit_cast<std::uint64_t>(fast_rate_) != std::bit_cast<std::uint64_t>(rate_rad_s)) {
    const std::vector<double>& r = rates();
    fast_before_.assign(r.size() + 1, 0);
    for (std::size_t i = 0; i < r.size(); ++i) fast_before_[i + 1] = fast_before_[i] + (r[i] > rate_rad_s ? 1u : 0u);
    fast_rate_ = rate_rad_s;
  }
  if (!hint) return false;
  // The intervals max_rate_rad_s() looks at: from t0's to t1's (at least t0's).
  std::size_t h1 = std::max((*hint)[1], (*hint)[0]);
  const std::size_t i0 = walk(t0_us, &(*hint)[0]);
  h1 = std::max(h1, i0);
  const std::size_t i1 = std::max(i0, walk(t1_us, &h1));
  *hint = {i0, i1};
  return fast_before_[i1 + 1] > fast_before_[i0];
}

double AttitudeTrack::max_rate_rad_s(double t0_us, double t1_us, std::size_t* hint) const {
  rates();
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
  const double margin_us = o.fit_lag ? o.max_lag_s * 1e6 : 0.0;
  const double lo = track.first_us() + margin_us, hi = track.last_us() - margin_us;
  track.faster_than(lo, lo, o.max_rate_rad_s, nullptr);  // its table, before the threads share it
  // Millions of readings: each half of the log on its own core.
  struct Part {
    std::vector<std::size_t> idx;
    std::size_t no_attitude = 0, fast = 0;
  };
  std::array<Part, 2> parts;
  detail::parallel_chunks(in.mag.size(), std::max(1u, std::min(2u, o.threads)), [&](unsigned part, std::size_t from, std::size_t to) {
    Part p;  // filled here, moved out once: the parts share a cache line
    p.idx.reserve(to - from);
    std::array<std::size_t, 2> hint{0, 0};
    for (std::size_t i = from; i < to; ++i) {
      const double t = static_cast<double>(in.mag[i].t_us);
      if (t < lo || t > hi || !in.mag[i].value.allFinite()) {
        ++p.no_attitude;
        continue;
      }
      // The rate around the reading, over the lag search's window, so no lag sees a fast turn.
      if (track.faster_than(t - margin_us, t + margin_us, o.max_rate_rad_s, &hint)) {
        ++p.fast;
        continue;
      }
      p.idx.push_back(i);
    }
    parts[part] = std::move(p);
  });
  std::vector<std::size_t> idx = std::move(parts[0].idx);
  idx.insert(idx.end(), parts[1].idx.begin(), parts[1].idx.end());
  for (const Part& p : parts) result->dropped_no_attitude += p.no_attitude, result->dropped_fast += p.fast;
  if (idx.size() > o.max_samples && o.max_samples > 0) {
    std::vector<std::size_t> thin;
    const double step = static_cast<double>(idx.size()) / static_cast<double>(o.max_samples);
    for (std::size_t k = 0; k < o.max_samples; ++k) thin.push_back(idx[static_cast<std::size_t>(static_cast<double>(k) * step)]);
    idx = std::move(thin);
  }
  return idx;
}

std::vector<std::vector<FlightPoint>> flight_points_at_lags(const FlightMagInput& in, const AttitudeTrack& track,
                                                            const std::vector<std::size_t>& idx, std::span<const double> lags_s) {
  std::vector<std::vector<FlightPoint>> pts(lags_s.size());
  for (auto& p : pts) p.reserve(idx.size());
  std::vector<std::size_t> hint(lags_s.size(), 0);
  std::vector<LoadCursor> load(lags_s.size(), LoadCursor(in.current));
  // The field in the compass's own axes: the body frame's turned back by the firmware's rotation.
  const bool turned = in.body_from_raw != Mat3::Identity();
  const Mat3 raw_from_body = in.body_from_raw.transpose();
  for (std::size_t i : idx) {
    const Sample& s = in.mag[i];
    const double t = static_cast<double>(s.t_us);
    for (std::size_t l = 0; l < lags_s.size(); ++l) {
      const double t_meas = t - lags_s[l] * 1e6;
      const Vec3 e_body = track.at(t_meas, &hint[l]).conjugate() * in.field_ned_gauss;
      pts[l].push_back({s.value, turned ? Vec3(raw_from_body * e_body) : e_body, load[l].at(t_meas)});
    }
  }
  return pts;
}

std::vector<FlightPoint> flight_points(const FlightMagInput& in, const AttitudeTrack& track, const std::vector<std::size_t>& idx,
                                       double lag_s) {
  return std::move(flight_points_at_lags(in, track, idx, std::span<const double>(&lag_s, 1)).front());
}

}  // namespace imucal::detail
