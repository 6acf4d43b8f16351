// The compass's heading against the log's yaw (issue 14, item 6): what a calibration changes in
// the one number a pilot sees.

#include "imucal/flight_heading.hpp"

#include <cmath>

#include "detail/robust_stats.hpp"
#include "fit/flight_mag_data.hpp"
#include "judge/flight_heading_track.hpp"

namespace imucal {

namespace {

constexpr double kDeg = 180 / M_PI;

double wrap180(double a) { return std::remainder(a, 360.0); }
double wrap360(double a) {
  const double w = std::fmod(a, 360.0);
  return w < 0 ? w + 360.0 : w;
}

}  // namespace

double yaw_deg_of(const Eigen::Quaterniond& q) {
  const Mat3 R = q.toRotationMatrix();
  return wrap360(std::atan2(R(1, 0), R(0, 0)) * kDeg);
}

double tilt_compensated_heading_deg(const Vec3& field_body, const Eigen::Quaterniond& q, double declination_deg) {
  // Levelled: the body vector in NED, turned back by the yaw (the yaw does not enter h's angle
  // except as the answer: h = Rz(yaw)ᵀ·R·m).
  const double yaw = yaw_deg_of(q) / kDeg;
  const Vec3 h = Eigen::AngleAxisd(-yaw, Vec3::UnitZ()) * (q * field_body);
  return wrap360(std::atan2(-h.y(), h.x()) * kDeg + declination_deg);
}

HeadingStats heading_against_yaw(std::span<const Sample> field, std::span<const AttitudeSample> attitude, double declination_deg,
                                 double lag_s, HeadingSeries* series, std::size_t series_points) {
  return detail::heading_against_yaw(field, detail::AttitudeTrack(attitude), declination_deg, lag_s, series, series_points);
}

}  // namespace imucal

namespace imucal::detail {

HeadingStats heading_against_yaw(std::span<const Sample> field, const AttitudeTrack& track, double declination_deg, double lag_s,
                                 HeadingSeries* series, std::size_t series_points) {
  HeadingStats st;
  if (track.empty() || field.empty()) return st;
  // Mean and RMS over at most kMaxSamples evenly spread readings: a long flight's millions add
  // nothing to two averages but time. The plotted series is a subset of those.
  constexpr std::size_t kMaxSamples = 100000;
  const std::size_t every = detail::subsample_stride(field.size(), kMaxSamples);
  const std::size_t stride = every * detail::subsample_stride(field.size() / every + 1, series_points);
  double sum = 0, ss = 0;
  std::size_t hint = 0;
  for (std::size_t i = 0; i < field.size(); i += every) {
    const double t = static_cast<double>(field[i].t_us) - lag_s * 1e6;
    if (t < track.first_us() || t > track.last_us() || !field[i].value.allFinite()) continue;
    const Eigen::Quaterniond q = track.at(t, &hint);
    const double hd = tilt_compensated_heading_deg(field[i].value, q, declination_deg), yd = yaw_deg_of(q);
    const double e = wrap180(hd - yd);
    sum += e, ss += e * e, ++st.n;
    if (series && i % stride == 0) {
      series->t_s.push_back(static_cast<double>(field[i].t_us - field.front().t_us) * 1e-6);
      series->error_deg.push_back(e);
      series->heading_deg.push_back(hd);
      series->log_yaw_deg.push_back(yd);
    }
  }
  if (st.n == 0) return st;
  st.mean_deg = sum / static_cast<double>(st.n);
  st.rms_deg = std::sqrt(ss / static_cast<double>(st.n));
  return st;
}

}  // namespace imucal::detail
