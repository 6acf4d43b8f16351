#pragma once
// A still warm-up: the board rests in one orientation while its chips warm from a cold start
// (the recording PX4's thermal calibration and ArduPilot's INS_TCAL learning use). Each
// sensor's offset follows a known cubic in the chip's temperature (coefficients drawn within
// the datasheets' temperature drift figures); noise from the datasheets.

#include <cstdint>
#include <string>
#include <vector>

#include "imucal/imucal.hpp"

namespace imucal::sim {

struct WarmupOptions {
  double duration_s = 1200;
  double rate_hz = 100;            ///< accelerometer and gyro; the barometer at 25 Hz
  double temp_start_degc = 10, temp_end_degc = 55;
  double time_constant_s = 0;      ///< of the warm-up; 0: duration / 3
  std::string imu = "icm42688p";
  double lat_deg = 47.4;           ///< the Earth's rotation seen by the gyro
  double tilt_deg = 3;             ///< the bench is not level: up to this tilt, random yaw
  double weather_pa_per_h = 0;     ///< the room's pressure drifting (confounds the baro fit)
  double baro_noise_pa = 1.0;      ///< MS5611 at OSR 4096: about 1 Pa RMS
  std::uint32_t seed = 1;
};

/// offset(T) = Σ c_k (T − tref)^k per axis, in the raw frame (subtracted by the firmware).
struct ThermalTruth {
  double tref_degc = 35;
  Eigen::Matrix<double, 3, 4> accel = Eigen::Matrix<double, 3, 4>::Zero();  ///< m/s², c0 = 0
  Eigen::Matrix<double, 3, 4> gyro = Eigen::Matrix<double, 3, 4>::Zero();   ///< rad/s, c0 = the bias at tref
  Eigen::Matrix<double, 1, 4> baro = Eigen::Matrix<double, 1, 4>::Zero();   ///< Pa, c0 = 0
  Vec3 earth_rate_rps = Vec3::Zero();    ///< constant in the gyro's reading (body frame)
  Vec3 accel_raw_level = Vec3::Zero();   ///< the accelerometer's raw reading at tref (pose and calibration error)
  double pressure_pa = 101325;
};

struct WarmupRecording {
  std::vector<Sample> accel, gyro;             ///< raw readings (sensor frame)
  std::vector<TemperatureReading> temperature; ///< the IMU chip's, one per IMU sample
  std::vector<BaroReading> baro;
  ThermalTruth truth;
};

/// Coefficients within the drift figures: ICM-42688-P accel ±0.15 mg/°C, gyro ±0.005 °/s/°C
/// (DS-000347 table 1/2), barometer offset ±0.75 Pa/K (BMP388 BST-BMP388-DS001); 2nd and 3rd
/// order terms a few tens of per cent of the linear one over ±25 °C.
ThermalTruth draw_thermal_truth(std::uint32_t seed);

/// The recording: `calibration` is the accelerometer's error (raw = M⁻¹·true − b) on top of which
/// the thermal offset adds.
WarmupRecording simulate_warmup(const WarmupOptions& options, const Affine& calibration);

}  // namespace imucal::sim
