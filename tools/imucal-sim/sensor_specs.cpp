#include "sensor_specs.hpp"

#include <algorithm>
#include <cmath>

namespace imucal::sim {

const std::vector<ImuSpec>& imu_specs() {
  // Typical noise densities; bandwidth: the −3 dB low-pass PX4's drivers configure (their
  // output is filtered well below the Nyquist band of the logged rate).
  static const std::vector<ImuSpec> specs = {
      {"icm42688p", Vec3::Constant(70), Vec3::Constant(0.0028), 258,
       "TDK ICM-42688-P datasheet DS-000347: accel 70 µg/√Hz, gyro 0.0028 °/s/√Hz (low-noise mode)"},
      {"bmi088", Vec3::Constant(175), Vec3::Constant(0.014), 230,
       "Bosch BMI088 datasheet BST-BMI088-DS001: accel 175 µg/√Hz, gyro 0.014 °/s/√Hz"},
      {"icm20602", Vec3::Constant(100), Vec3::Constant(0.004), 218,
       "TDK ICM-20602 datasheet DS-000176: accel 100 µg/√Hz, gyro 0.004 °/s/√Hz"},
  };
  return specs;
}

const std::vector<MagSpec>& mag_specs() {
  static const std::vector<MagSpec> specs = {
      {"ist8310", Vec3(3.0, 3.0, 3.0), "iSentek IST8310 datasheet: 0.3 µT/LSB, noise about one LSB (3 mG) per axis"},
      {"rm3100", Vec3(0.15, 0.15, 0.15), "PNI RM3100 datasheet: 15 nT (0.15 mG) noise at cycle count 200"},
      {"lis3mdl", Vec3(3.2, 3.2, 4.1), "ST LIS3MDL datasheet: RMS noise 3.2 mG (x, y), 4.1 mG (z), ±4 G, ultra-high-performance"},
  };
  return specs;
}

const ImuSpec* find_imu(std::string_view name) {
  for (const ImuSpec& s : imu_specs())
    if (s.name == name) return &s;
  return nullptr;
}

const MagSpec* find_mag(std::string_view name) {
  for (const MagSpec& s : mag_specs())
    if (s.name == name) return &s;
  return nullptr;
}

double white_sigma(double density, double bandwidth_hz, double rate_hz) {
  const double band = std::min(bandwidth_hz * M_PI / 2, rate_hz / 2);
  return density * std::sqrt(band);
}

Vec3 accel_sigma_mps2(const ImuSpec& s, double rate_hz) {
  constexpr double kUgToMps2 = 9.80665e-6;
  Vec3 v;
  for (int a = 0; a < 3; ++a) v(a) = white_sigma(s.accel_ug_per_rthz(a) * kUgToMps2, s.bandwidth_hz, rate_hz);
  return v;
}

Vec3 gyro_sigma_rps(const ImuSpec& s, double rate_hz) {
  Vec3 v;
  for (int a = 0; a < 3; ++a) v(a) = white_sigma(s.gyro_dps_per_rthz(a) * M_PI / 180, s.bandwidth_hz, rate_hz);
  return v;
}

Vec3 mag_sigma_gauss(const MagSpec& s) { return s.rms_mgauss * 1e-3; }

}  // namespace imucal::sim
