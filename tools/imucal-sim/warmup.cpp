#include "warmup.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "sensor_specs.hpp"

namespace imucal::sim {

ThermalTruth draw_thermal_truth(std::uint32_t seed) {
  std::mt19937_64 rng(seed * 7919u + 17u);
  std::uniform_real_distribution<double> u(-1, 1);
  ThermalTruth t;
  const double accel_lin = 0.15e-3 * 9.80665, gyro_lin = 0.005 * M_PI / 180, baro_lin = 0.75;
  for (int a = 0; a < 3; ++a) {
    t.accel(a, 1) = accel_lin * u(rng);
    t.accel(a, 2) = 0.3 * accel_lin / 25 * u(rng);
    t.accel(a, 3) = 0.2 * accel_lin / 625 * u(rng);
    t.gyro(a, 0) = 0.02 * u(rng);  // the bias at tref, rad/s
    t.gyro(a, 1) = gyro_lin * u(rng);
    t.gyro(a, 2) = 0.3 * gyro_lin / 25 * u(rng);
    t.gyro(a, 3) = 0.2 * gyro_lin / 625 * u(rng);
  }
  t.baro(0, 1) = baro_lin * u(rng);
  t.baro(0, 2) = 0.3 * baro_lin / 25 * u(rng);
  t.baro(0, 3) = 0.2 * baro_lin / 625 * u(rng);
  return t;
}

namespace {

template <int Rows>
Eigen::Matrix<double, Rows, 1> poly(const Eigen::Matrix<double, Rows, 4>& c, double dt) {
  return c.col(0) + dt * (c.col(1) + dt * (c.col(2) + dt * c.col(3)));
}

}  // namespace

WarmupRecording simulate_warmup(const WarmupOptions& o, const Affine& cal) {
  WarmupRecording w;
  w.truth = draw_thermal_truth(o.seed);
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> n01(0, 1);
  std::uniform_real_distribution<double> u01(0, 1);
  const ImuSpec* spec = find_imu(o.imu);
  if (spec == nullptr) spec = &imu_specs().front();
  const Vec3 sa = accel_sigma_mps2(*spec, o.rate_hz), sg = gyro_sigma_rps(*spec, o.rate_hz);
  // The board's attitude on the bench: a small tilt about a random axis, a random heading.
  const double yaw = 2 * M_PI * u01(rng), tilt = o.tilt_deg * M_PI / 180 * u01(rng), axis = 2 * M_PI * u01(rng);
  const Eigen::Quaterniond q = Eigen::AngleAxisd(yaw, Vec3::UnitZ()) *
                               Eigen::AngleAxisd(tilt, Vec3(std::cos(axis), std::sin(axis), 0));
  const Mat3 Rt = q.toRotationMatrix().transpose();  // world (NED) to body
  const Vec3 f_body = Rt * Vec3(0, 0, -9.80665);
  const double lat = o.lat_deg * M_PI / 180, omega_e = 7.292115e-5;
  w.truth.earth_rate_rps = Rt * Vec3(omega_e * std::cos(lat), 0, -omega_e * std::sin(lat));
  w.truth.accel_raw_level = cal.invert(f_body);
  const double tau = o.time_constant_s > 0 ? o.time_constant_s : o.duration_s / 3;
  auto temp_at = [&](double t_s) { return o.temp_end_degc - (o.temp_end_degc - o.temp_start_degc) * std::exp(-t_s / tau); };
  const std::size_t n = static_cast<std::size_t>(o.duration_s * o.rate_hz);
  const std::uint32_t imu_id = 2490378, baro_id = 6620172;  // shapes of PX4 device ids (SPI bus, address, type)
  (void)imu_id;
  const double lsb_degc = 1 / 132.48;  // ICM-42688-P temperature sensitivity
  for (std::size_t i = 0; i < n; ++i) {
    const double t_s = static_cast<double>(i) / o.rate_hz;
    const std::int64_t t_us = 1000000 + std::llround(t_s * 1e6);
    const double temp = temp_at(t_s);
    const double dt = temp - w.truth.tref_degc;
    const Vec3 na(n01(rng), n01(rng), n01(rng)), ng(n01(rng), n01(rng), n01(rng));
    w.accel.push_back({t_us, {SensorKind::kAccel, 0}, Vec3(w.truth.accel_raw_level + poly<3>(w.truth.accel, dt) + sa.cwiseProduct(na))});
    w.gyro.push_back({t_us, {SensorKind::kGyro, 0}, Vec3(w.truth.earth_rate_rps + poly<3>(w.truth.gyro, dt) + sg.cwiseProduct(ng))});
    const double measured = std::round((temp + 0.01 * n01(rng)) / lsb_degc) * lsb_degc;
    w.temperature.push_back({t_us, {SensorKind::kAccel, 0}, measured});
  }
  const double baro_rate_hz = 25;
  for (std::size_t i = 0; i < static_cast<std::size_t>(o.duration_s * baro_rate_hz); ++i) {
    const double t_s = static_cast<double>(i) / baro_rate_hz;
    const double temp = temp_at(t_s), dt = temp - w.truth.tref_degc;
    const double p = w.truth.pressure_pa + o.weather_pa_per_h * t_s / 3600 + poly<1>(w.truth.baro, dt)(0) + o.baro_noise_pa * n01(rng);
    w.baro.push_back({1000000 + std::llround(t_s * 1e6), 0, baro_id, p, temp + 0.01 * n01(rng)});
  }
  return w;
}

}  // namespace imucal::sim
