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

namespace {

// tilt_compensated_heading_deg() with the yaw of q (yaw_deg_of) already known.
double heading_deg(const Vec3& field_body, const Eigen::Quaterniond& q, double q_yaw_deg, double declination_deg) {
  // Levelled: the body vector in NED, turned back by the yaw (the yaw does not enter h's angle
  // except as the answer: h = Rz(yaw)ᵀ·R·m).
  const double yaw = q_yaw_deg / kDeg;
  const Vec3 h = Eigen::AngleAxisd(-yaw, Vec3::UnitZ()) * (q * field_body);
  return wrap360(std::atan2(-h.y(), h.x()) * kDeg + declination_deg);
}

}  // namespace

double tilt_compensated_heading_deg(const Vec3& field_body, const Eigen::Quaterniond& q, double declination_deg) {
  return heading_deg(field_body, q, yaw_deg_of(q), declination_deg);
}

HeadingStats heading_against_yaw(std::span<const Sample> field, std::span<const AttitudeSample> attitude, double declination_deg,
                                 double lag_s, HeadingSeries* series, std::size_t series_points) {
  return detail::heading_against_yaw(field, detail::AttitudeTrack(attitude), declination_deg, lag_s, series, series_points);
}

}  // namespace imucal

namespace imucal::detail {

HeadingStats heading_against_yaw(std::span<const Sample> field, const AttitudeTrack& track, double declination_deg, double lag_s,
                                 HeadingSeries* series, std::size_t series_points) {
  HeadingField f{[&](std::size_t i) { return field[i].value; }, series, {}};
  headings_against_yaw(field, {&f, 1}, track, declination_deg, lag_s, series_points);
  return f.stats;
}

void headings_against_yaw(std::span<const Sample> times, std::span<HeadingField> fields, const AttitudeTrack& track,
                          double declination_deg, double lag_s, std::size_t series_points) {
  for (HeadingField& f : fields) f.stats = {};
  if (track.empty() || times.empty()) return;
  // Mean and RMS over at most kMaxSamples evenly spread readings: a long flight's millions add
  // nothing to two averages but time. The plotted series is a subset of those.
  constexpr std::size_t kMaxSamples = 100000;
  const std::size_t every = detail::subsample_stride(times.size(), kMaxSamples);
  const std::size_t stride = every * detail::subsample_stride(times.size() / every + 1, series_points);
  std::vector<double> sum(fields.size(), 0.0), ss(fields.size(), 0.0);
  std::size_t hint = 0;
  for (std::size_t i = 0; i < times.size(); i += every) {
    const double t = static_cast<double>(times[i].t_us) - lag_s * 1e6;
    if (t < track.first_us() || t > track.last_us()) continue;
    const Eigen::Quaterniond q = track.at(t, &hint);  // one lookup for every field
    const double yd = yaw_deg_of(q);
    for (std::size_t k = 0; k < fields.size(); ++k) {
      HeadingField& f = fields[k];
      const Vec3 m = f.value(i);
      if (!m.allFinite()) continue;
      const double hd = heading_deg(m, q, yd, declination_deg);
      const double e = wrap180(hd - yd);
      sum[k] += e, ss[k] += e * e, ++f.stats.n;
      if (f.series && i % stride == 0) {
        f.series->t_s.push_back(static_cast<double>(times[i].t_us - times.front().t_us) * 1e-6);
        f.series->error_deg.push_back(e);
        f.series->heading_deg.push_back(hd);
        f.series->log_yaw_deg.push_back(yd);
      }
    }
  }
  for (std::size_t k = 0; k < fields.size(); ++k) {
    HeadingStats& st = fields[k].stats;
    if (st.n == 0) continue;
    st.mean_deg = sum[k] / static_cast<double>(st.n);
    st.rms_deg = std::sqrt(ss[k] / static_cast<double>(st.n));
  }
}

}  // namespace imucal::detail
