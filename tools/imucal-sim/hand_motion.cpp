#include "hand_motion.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "sensor_specs.hpp"

namespace imucal::sim {

MinJerk min_jerk(double tau) {
  const double t = std::clamp(tau, 0.0, 1.0), t2 = t * t, t3 = t2 * t;
  return {t3 * (10 - 15 * t + 6 * t2), 30 * t2 * (1 - t) * (1 - t), 60 * t * (1 - t) * (1 - 2 * t)};
}

namespace {

using Quat = Eigen::Quaterniond;

// The commanded motion: a hold (rest at q0) or a minimum-jerk turn from q0 by `angle` about
// the body axis `axis`, with a hand translation `shift_m` (world frame) along the same profile.
struct Segment {
  double t0 = 0, t1 = 0;
  Quat q0 = Quat::Identity();
  Vec3 axis = Vec3::UnitX();
  double angle = 0;
  Vec3 shift_m = Vec3::Zero();
  bool move = false;
};

struct Commanded {
  Quat q;          // body → world (NED)
  Vec3 omega;      // body rate, rad/s
  Vec3 accel_lin;  // world linear acceleration, m/s²
};

Commanded evaluate(const Segment& s, double t) {
  if (!s.move) return {s.q0, Vec3::Zero(), Vec3::Zero()};
  const double T = s.t1 - s.t0;
  const MinJerk m = min_jerk((t - s.t0) / T);
  const Quat q = s.q0 * Quat(Eigen::AngleAxisd(s.angle * m.s, s.axis));
  return {q, s.axis * (s.angle * m.ds / T), s.shift_m * (m.dds / (T * T))};
}

// A small oscillation about a fixed body axis: angle and rate at t.
struct Wobble {
  Vec3 axis = Vec3::UnitX();
  double amp_rad = 0, freq_hz = 0, phase = 0;
  double angle(double t) const { return amp_rad * std::sin(2 * M_PI * freq_hz * t + phase); }
  double rate(double t) const { return amp_rad * 2 * M_PI * freq_hz * std::cos(2 * M_PI * freq_hz * t + phase); }
};

Vec3 random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0, 1);
  return Vec3(n(rng), n(rng), n(rng)).normalized();
}

Quat pose_quat(const Vec3& dir, double yaw) {
  const Quat tilt = Quat::FromTwoVectors(dir.normalized(), Vec3(0, 0, -1));
  return Quat(Eigen::AngleAxisd(yaw, Vec3::UnitZ())) * tilt;
}

Segment move_between(const Quat& a, const Quat& b, double t0, double secs, double shift_max, std::mt19937_64& rng) {
  Segment s;
  s.t0 = t0, s.t1 = t0 + secs, s.q0 = a, s.move = true;
  const Eigen::AngleAxisd aa(a.inverse() * b);
  s.axis = aa.angle() > 1e-12 ? aa.axis() : Vec3::UnitX();
  s.angle = aa.angle();
  std::uniform_real_distribution<double> u(0, 1);
  s.shift_m = random_unit(rng) * shift_max * u(rng);
  return s;
}

// The session's timeline: holds at the directions, moves between, then the tumble.
std::vector<Segment> timeline(const std::vector<Vec3>& dirs, const HandOptions& o, std::mt19937_64& rng,
                              std::vector<HoldSpan>* holds, double* tumble_begin) {
  std::uniform_real_distribution<double> u(0, 1);
  auto draw = [&](double lo, double hi) { return lo + (hi - lo) * u(rng); };
  std::vector<Segment> segs;
  double t = 0;
  std::normal_distribution<double> n01(0, 1);
  auto placed = [&](const Vec3& d) {  // the pose as a person places it: a few degrees off
    const Vec3 axis = d.normalized().cross(random_unit(rng)).normalized();
    const double tilt = o.pose_error_deg * M_PI / 180 * n01(rng), yaw = 2 * M_PI * u(rng);
    return pose_quat(Eigen::AngleAxisd(tilt, axis) * d, o.random_yaw ? yaw : 0.0);
  };
  Quat cur = dirs.empty() ? Quat::Identity() : placed(dirs[0]);
  for (std::size_t i = 0; i < dirs.size(); ++i) {
    if (i > 0) {
      const Quat next = placed(dirs[i]);
      const double secs = draw(o.move_min_s, o.move_max_s);
      segs.push_back(move_between(cur, next, t, secs, o.translation_m, rng));
      t += secs;
      cur = next;
    }
    const double hold = draw(o.hold_min_s, o.hold_max_s);
    Segment h;
    h.t0 = t, h.t1 = t + hold, h.q0 = cur;
    segs.push_back(h);
    holds->push_back({t, t + hold, (cur.inverse() * Vec3(0, 0, -1)).normalized()});
    t += hold;
  }
  *tumble_begin = t;
  const double end = t + o.tumble_s;
  while (t < end) {
    Quat next(Eigen::AngleAxisd(draw(0.6, 1.0) * M_PI, random_unit(rng)));
    next = cur * next;
    const double secs = std::min(end - t, draw(0.7, 1.7));
    segs.push_back(move_between(cur, next, t, secs, o.translation_m, rng));
    t += secs;
    cur = next;
  }
  Segment last;  // a moment of rest at the end, so the last move completes
  last.t0 = t, last.t1 = t + 0.5, last.q0 = cur;
  segs.push_back(last);
  return segs;
}

// Motor vibration: a rotor frequency and its harmonic. A logged sample is the mean over its
// interval (the sensor's own filter and the driver's averaging), so it arrives attenuated and
// aliased as it would.
struct Vibration {
  double freq_hz = 0;
  Vec3 phase = Vec3::Zero();
  static double mean_sin(double w, double phi, double t, double T) {
    return (std::cos(w * (t - T) + phi) - std::cos(w * t + phi)) / (w * T);
  }
  Vec3 accel(double t, double T) const {
    const double w = 2 * M_PI * freq_hz;
    Vec3 v;
    for (int a = 0; a < 3; ++a) v(a) = 1.5 * mean_sin(w, phase(a), t, T) + 0.5 * mean_sin(2 * w, 2 * phase(a), t, T);
    return v;
  }
  Vec3 gyro(double t, double T) const {
    const double w = 2 * M_PI * freq_hz;
    Vec3 v;
    for (int a = 0; a < 3; ++a) v(a) = 0.02 * mean_sin(w, phase(a) + 1.0, t, T);
    return v;
  }
};

}  // namespace

HandRecording simulate_hand_recording(const Truth& truth, const std::vector<Vec3>& directions, const HandOptions& o) {
  HandRecording rec;
  const ImuSpec* imu = find_imu(o.imu);
  const MagSpec* magspec = find_mag(o.mag);
  if (imu == nullptr || magspec == nullptr || !(o.rate_hz > 0)) return rec;
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> n01(0, 1);
  const std::vector<Segment> segs = timeline(directions, o, rng, &rec.holds, &rec.tumble_begin_s);
  const double hand = o.on_table ? 0.0 : 1.0;
  const Wobble tremor{random_unit(rng), hand * o.tremor_deg * M_PI / 180, 8 + 4 * u(rng), 2 * M_PI * u(rng)};
  const Wobble sway{random_unit(rng), hand * o.sway_deg * M_PI / 180, 0.2 + 0.3 * u(rng), 2 * M_PI * u(rng)};
  const Vibration vib{80 + 120 * u(rng), Vec3(6 * u(rng), 6 * u(rng), 6 * u(rng))};
  rec.accel_sigma = accel_sigma_mps2(*imu, o.rate_hz);
  rec.gyro_sigma = gyro_sigma_rps(*imu, o.rate_hz);
  rec.mag_sigma = mag_sigma_gauss(*magspec);
  Vec3 bias(o.gyro_bias_max_rps * (2 * u(rng) - 1), o.gyro_bias_max_rps * (2 * u(rng) - 1),
            o.gyro_bias_max_rps * (2 * u(rng) - 1));
  rec.gyro_bias_start_rps = bias;
  const Mat3 Ma_inv = truth.accel.M.inverse(), Mm_inv = truth.mag.M.inverse(), Mg_inv = o.gyro_M.inverse();
  const double dt = 1.0 / o.rate_hz, end = segs.back().t1;
  const Vec3 g_world(0, 0, o.gravity_mps2);
  std::vector<Sample> acc, gyr, mag;
  std::size_t seg = 0, bias_n = 0;
  Vec3 bias_sum = Vec3::Zero();
  for (std::int64_t k = 0;; ++k) {
    const double t = static_cast<double>(k) * dt;
    if (t >= end) break;
    bias += o.gyro_bias_walk_rps_rts * std::sqrt(dt) * Vec3(n01(rng), n01(rng), n01(rng));
    if (u(rng) < o.drop_prob) continue;
    while (seg + 1 < segs.size() && t >= segs[seg].t1) ++seg;
    const Commanded c = evaluate(segs[seg], t);
    // Attitude = commanded · tremor · sway, each about a fixed body axis.
    const Quat r1(Eigen::AngleAxisd(tremor.angle(t), tremor.axis)), r2(Eigen::AngleAxisd(sway.angle(t), sway.axis));
    const Quat q = c.q * r1 * r2;
    const Vec3 omega = (r1 * r2).inverse() * c.omega + r2.inverse() * (tremor.axis * tremor.rate(t)) +
                       sway.axis * sway.rate(t);
    const Mat3 Rt = q.toRotationMatrix().transpose();
    Vec3 f = Rt * (c.accel_lin - g_world);
    Vec3 w = omega;
    if (o.vibration) f += vib.accel(t, dt), w += vib.gyro(t, dt);
    const Vec3 m = Rt * o.field_world_gauss;
    const std::int64_t t_us = std::llround((t + o.jitter_frac * dt * (2 * u(rng) - 1)) * 1e6);
    const Vec3 na(n01(rng), n01(rng), n01(rng)), ng(n01(rng), n01(rng), n01(rng)), nm(n01(rng), n01(rng), n01(rng));
    rec.move_rate_dps.push_back(static_cast<float>(c.omega.norm() * 180 / M_PI));
    acc.push_back({t_us, {SensorKind::kAccel, 0}, Vec3(Ma_inv * f - truth.accel.b + rec.accel_sigma.cwiseProduct(na))});
    gyr.push_back({t_us, {SensorKind::kGyro, 0}, Vec3(Mg_inv * w + bias + rec.gyro_sigma.cwiseProduct(ng))});
    if (!segs[seg].move) bias_sum += bias, ++bias_n;
    mag.push_back({t_us, {SensorKind::kMag, 0}, Vec3(Mm_inv * m - truth.mag.b + rec.mag_sigma.cwiseProduct(nm))});
  }
  if (bias_n > 0) rec.gyro_bias_mean_rps = bias_sum / static_cast<double>(bias_n);
  rec.samples.reserve(acc.size() * 3);
  rec.samples.insert(rec.samples.end(), acc.begin(), acc.end());
  rec.samples.insert(rec.samples.end(), gyr.begin(), gyr.end());
  rec.samples.insert(rec.samples.end(), mag.begin(), mag.end());
  return rec;
}

}  // namespace imucal::sim
