#pragma once
/// @file thermal.hpp
/// Thermal compensation: how an accelerometer's, a gyro's or a barometer's offset changes with
/// the chip's temperature, fitted from a still warm-up, in the polynomial form the firmwares
/// store (PX4's TC_A*, TC_G*, TC_B*; ArduPilot's INS_TCALn_*).

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "imucal/expected.hpp"
#include "imucal/export.hpp"
#include "imucal/types.hpp"

namespace imucal {

/// A reading of a sensor chip's own thermometer.
struct TemperatureReading {
  std::int64_t t_us = 0;
  SensorId id;            ///< the accelerometer or gyro whose chip it is
  double temp_degc = 0;
};

/// One barometer reading (pressure with its chip's temperature).
struct BaroReading {
  std::int64_t t_us = 0;
  int instance = 0;
  std::uint32_t device_id = 0;
  double pressure_pa = 0;
  double temp_degc = 0;
};

/// What a thermal fit describes.
enum class ThermalSensor : std::uint8_t { kAccel, kGyro, kBaro };
/// "accel", "gyro", "baro".
IMUCAL_EXPORT std::string_view to_string(ThermalSensor s);

/// offset(T) = Σₖ coeff(axis, k)·(clamp(T, tmin, tmax) − tref)ᵏ, per axis: PX4's
/// calc_thermal_offsets form. The firmware subtracts it from the raw reading.
struct ThermalPolynomial {
  double tref_degc = 0, tmin_degc = 0, tmax_degc = 0;
  Eigen::MatrixXd coeff;  ///< axes × (order + 1), constant term first
  int axes() const { return static_cast<int>(coeff.rows()); }
  int order() const { return static_cast<int>(coeff.cols()) - 1; }
  IMUCAL_EXPORT double offset(int axis, double temp_degc) const;
  /// The three axes' offsets (axes() == 3).
  IMUCAL_EXPORT Vec3 offset3(double temp_degc) const;
};

/// One block of still data: the means the fit uses (and the report plots).
struct ThermalBlock {
  double t_s = 0;              ///< middle of the block, from the stream's first sample
  double temp_degc = 0;        ///< mean temperature
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();  ///< mean reading (baro: pressure in x)
  std::size_t samples = 0;
  int group = 0;               ///< the still span it belongs to (accelerometer: one intercept each)
};

/// The fitted thermal offset of one sensor.
struct ThermalResult {
  ThermalSensor sensor = ThermalSensor::kGyro;
  int instance = 0;
  std::uint32_t device_id = 0;   ///< from the log (0: unknown)
  std::string unit;              ///< "m/s^2", "rad/s", "Pa"
  ThermalPolynomial poly;        ///< what the firmware would subtract
  Eigen::MatrixXd sigma;         ///< 1σ of each coefficient (same shape)
  /// The temperature where the offset is zero (accelerometer and barometer): the existing
  /// calibration was made there, so it stays valid. The gyro's offset is whole (its bias).
  double zero_at_degc = 0;
  std::string zero_at_source;    ///< "CAL_ACC0_TEMP", "INS_ACC1_CALTEMP", "mid-range", "bias"
  std::vector<double> residual_rms;  ///< per axis, of the block means about the fit
  std::vector<ThermalBlock> blocks;  ///< the data fitted
  std::size_t samples = 0;       ///< still samples used
  double duration_s = 0;         ///< of the stream
  double still_fraction = 0;     ///< of the stream's time
  int orientations = 1;          ///< still orientations (accelerometer: one intercept each)
  /// How far the offset moves over the range, per axis, unit of the sensor (max − min).
  Eigen::Vector3d change = Eigen::Vector3d::Zero();
  std::vector<std::string> notes;  ///< what was undone or assumed
};

/// Options of the thermal fit.
struct ThermalTaskOptions {
  enum class Mode : std::uint8_t { kAuto, kOn, kOff };
  Mode mode = Mode::kAuto;     ///< auto: when the input is a still warm-up
  int imu_order = 3;           ///< accelerometer and gyro polynomial order (the firmwares store 3)
  int baro_order = 5;          ///< PX4's TC_B* order
  double block_s = 2.0;        ///< still data is averaged in blocks of this length
  double min_span_degc = 5.0;  ///< a narrower temperature range is refused
  /// Auto: a log is a still warm-up when its temperature rises by at least this much and it is
  /// still for at least auto_still_fraction of its time.
  double auto_span_degc = 8.0;
  double auto_still_fraction = 0.6;
  IMUCAL_EXPORT bool is_valid(std::string* why) const;
};

/// The temperature at time t_us, linearly between readings (time-ordered), held at the ends;
/// nullopt when there are none.
IMUCAL_EXPORT std::optional<double> temperature_at(const std::vector<TemperatureReading>& readings, std::int64_t t_us);

/// Fits offset(T) to blocks: one intercept per orientation group when `per_group` (the
/// accelerometer, whose mean depends on the pose), else one. `order` ≥ 1. The constant term
/// makes the offset zero at `zero_at_degc` when given (clamped to the range; with several
/// groups, the mid-range when not given), else it is the intercept (the gyro's whole bias).
/// σ from the scatter of the blocks about the fit, widened for the correlation of neighbouring
/// blocks (AR(1)).
IMUCAL_EXPORT Expected<ThermalResult> fit_thermal_blocks(const std::vector<ThermalBlock>& blocks, int axes, int order,
                                                         bool per_group, double min_span_degc,
                                                         std::optional<double> zero_at_degc = std::nullopt);

/// ArduPilot's INS_TCALn correction (AP_InertialSensor_tempcal): the firmware subtracts
/// p(T − tmid) − p(cal_temp − tmid), p without its constant, coefficients stored × 1e6.
struct ArduPilotTcal {
  double tmin_degc = 0, tmax_degc = 0;
  Eigen::Matrix3d accel_coeff = Eigen::Matrix3d::Zero();  ///< column k-1: order k (as stored / 1e6)
  Eigen::Matrix3d gyro_coeff = Eigen::Matrix3d::Zero();
  /// What the firmware subtracts from a reading at `temp_degc`, calibrated at `cal_temp_degc`.
  IMUCAL_EXPORT Vec3 correction(const Eigen::Matrix3d& coeff, double temp_degc, double cal_temp_degc) const;
};

}  // namespace imucal
