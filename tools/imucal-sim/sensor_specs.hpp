#pragma once
// White-noise figures of the sensors on current Pixhawk boards, from their datasheets, and the
// per-sample σ they give at a sample rate.

#include <string>
#include <string_view>
#include <vector>

#include "imucal/types.hpp"

namespace imucal::sim {

/// An accelerometer + gyroscope: noise densities per axis (x, y, z).
struct ImuSpec {
  std::string_view name;
  Vec3 accel_ug_per_rthz;    ///< accelerometer noise density, µg/√Hz
  Vec3 gyro_dps_per_rthz;    ///< gyroscope noise density, °/s/√Hz
  double bandwidth_hz;       ///< the low-pass the driver runs the sensor with (−3 dB)
  std::string_view source;   ///< datasheet and table
};

/// A magnetometer: RMS noise per axis at the output data rate Pixhawk drivers use.
struct MagSpec {
  std::string_view name;
  Vec3 rms_mgauss;
  std::string_view source;
};

const std::vector<ImuSpec>& imu_specs();
const std::vector<MagSpec>& mag_specs();
/// nullptr when the name is unknown.
const ImuSpec* find_imu(std::string_view name);
const MagSpec* find_mag(std::string_view name);

/// Per-sample σ of white noise of density `density` through the smaller of the sensor's
/// bandwidth and the Nyquist band of `rate_hz` (noise-equivalent bandwidth π/2 of a
/// first-order −3 dB frequency).
double white_sigma(double density, double bandwidth_hz, double rate_hz);

/// Per-axis σ of one sample: accelerometer m/s², gyroscope rad/s.
Vec3 accel_sigma_mps2(const ImuSpec& s, double rate_hz);
Vec3 gyro_sigma_rps(const ImuSpec& s, double rate_hz);
Vec3 mag_sigma_gauss(const MagSpec& s);

}  // namespace imucal::sim
