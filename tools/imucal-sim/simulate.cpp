#include "simulate.hpp"

#include <Eigen/Geometry>
#include <cmath>

namespace imucal::sim {

std::vector<Vec3> course_directions() {
  std::vector<Vec3> d;
  for (const Pose& p : course_poses()) d.push_back(p.direction);
  return d;
}

std::vector<Vec3> sphere_directions(int n) {
  std::vector<Vec3> d;
  const double ga = M_PI * (3 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1 - (2 * i + 1.0) / n, r = std::sqrt(1 - z * z);
    d.emplace_back(r * std::cos(ga * i), r * std::sin(ga * i), z);
  }
  return d;
}

Truth example_truth() {
  Truth t;
  t.accel.M << 1.012, 0.004, -0.003, 0.0, 0.987, 0.006, 0.0, 0.0, 1.021;
  t.accel.b << 0.15, -0.22, 0.31;
  t.mag.M << 1.08, 0.03, -0.02, 0.03, 0.95, 0.04, -0.02, 0.04, 1.02;
  t.mag.b << -0.12, 0.05, 0.2;
  t.gyro_bias_rps << 0.01, -0.02, 0.005;
  return t;
}

namespace {

using Quat = Eigen::Quaterniond;

// Body-to-world rotation whose body reads specific force along `dir` (world up = −z, NED).
Quat pose_for(const Vec3& dir, double yaw) {
  const Quat tilt = Quat::FromTwoVectors(dir.normalized(), Vec3(0, 0, -1));
  return Quat(Eigen::AngleAxisd(yaw, Vec3::UnitZ())) * tilt;
}

Quat random_quat(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0, 1);
  Quat q(n(rng), n(rng), n(rng), n(rng));
  q.normalize();
  return q;
}

}  // namespace

std::vector<Sample> simulate_recording(const Truth& truth, const std::vector<Vec3>& directions,
                                       const RecordingOptions& o) {
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> n01(0, 1);
  std::uniform_real_distribution<double> u01(0, 1);
  const Mat3 Ma_inv = truth.accel.M.inverse(), Mm_inv = truth.mag.M.inverse();
  const Vec3 f_world(0, 0, -o.gravity_mps2);
  std::vector<Sample> accel, gyro, mag;
  const double dt = 1.0 / o.rate_hz;
  std::int64_t k = 0;
  auto emit = [&](const Quat& q, const Vec3& omega_body, const Vec3& extra_acc_body) {
    const std::int64_t t_us = std::llround(static_cast<double>(k) * dt * 1e6);
    ++k;
    const Mat3 Rt = q.toRotationMatrix().transpose();
    const Vec3 f = Rt * f_world + extra_acc_body;
    const Vec3 m = Rt * o.field_world_gauss;
    const Vec3 noise_a(n01(rng), n01(rng), n01(rng)), noise_g(n01(rng), n01(rng), n01(rng)),
        noise_m(n01(rng), n01(rng), n01(rng));
    accel.push_back({t_us, {SensorKind::kAccel, 0}, Vec3(Ma_inv * f - truth.accel.b + o.accel_noise * noise_a)});
    gyro.push_back({t_us, {SensorKind::kGyro, 0}, Vec3(omega_body + truth.gyro_bias_rps + o.gyro_noise * noise_g)});
    mag.push_back({t_us, {SensorKind::kMag, 0}, Vec3(Mm_inv * m - truth.mag.b + o.mag_noise * noise_m)});
  };
  auto move = [&](const Quat& a, const Quat& b, double secs) {
    const int steps = std::max(1, static_cast<int>(std::lround(secs * o.rate_hz)));
    const Quat rel = a.inverse() * b;
    const Eigen::AngleAxisd aa(rel);
    const Vec3 omega = aa.axis() * aa.angle() / secs;  // body frame, constant along the slerp
    const double bump = 0.8 * o.gravity_mps2 * 0.1;    // the hand's own acceleration
    for (int s = 0; s < steps; ++s) {
      const double x = static_cast<double>(s) / steps;
      const Quat q = a.slerp(x, b);
      emit(q, omega, Vec3(bump * std::sin(2 * M_PI * x), 0.5 * bump * std::sin(4 * M_PI * x), 0));
    }
  };
  Quat cur = directions.empty() ? Quat::Identity() : pose_for(directions[0], 0);
  for (std::size_t i = 0; i < directions.size(); ++i) {
    const Quat target = pose_for(directions[i], 2 * M_PI * u01(rng));
    if (i > 0) move(cur, target, o.move_s);
    cur = target;
    const int hold = static_cast<int>(std::lround(o.hold_s * o.rate_hz));
    for (int s = 0; s < hold; ++s) emit(cur, Vec3::Zero(), Vec3::Zero());
  }
  double left = o.tumble_s;
  while (left > 0) {
    const Quat target = random_quat(rng);
    const double secs = std::min(left, 0.7 + u01(rng));
    move(cur, target, secs);
    cur = target;
    left -= secs;
  }
  std::vector<Sample> all;
  all.reserve(accel.size() * 3);
  all.insert(all.end(), accel.begin(), accel.end());
  all.insert(all.end(), gyro.begin(), gyro.end());
  all.insert(all.end(), mag.begin(), mag.end());
  return all;
}

std::vector<FeaturePoint> simulate_feature_points(const Affine& truth, const std::vector<Vec3>& directions,
                                                  double magnitude, double sigma, std::size_t count,
                                                  std::mt19937_64& rng) {
  std::normal_distribution<double> n01(0, 1);
  const Mat3 Minv = truth.M.inverse();
  const double s_mean = sigma / std::sqrt(static_cast<double>(count));
  std::vector<FeaturePoint> out;
  for (const Vec3& d : directions) {
    FeaturePoint fp;
    fp.mean = Minv * (magnitude * d.normalized()) - truth.b + s_mean * Vec3(n01(rng), n01(rng), n01(rng));
    fp.cov = Mat3::Identity() * s_mean * s_mean;
    fp.count = count;
    out.push_back(fp);
  }
  return out;
}

std::vector<Vec3> simulate_mag_sphere(const Affine& truth, std::size_t n, double field, double sigma,
                                      std::mt19937_64& rng) {
  std::normal_distribution<double> n01(0, 1);
  const Mat3 Minv = truth.M.inverse();
  std::vector<Vec3> out;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 u = Vec3(n01(rng), n01(rng), n01(rng)).normalized();
    out.push_back(Minv * (field * u) - truth.b + sigma * Vec3(n01(rng), n01(rng), n01(rng)));
  }
  return out;
}

}  // namespace imucal::sim
