#pragma once
/// @file types.hpp
/// Basic value types shared by every stage: vectors, sensor identities and samples.

#include <Eigen/Core>
#include <Eigen/LU>  // Affine::invert, FirmwareCalibration::to_raw
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "imucal/export.hpp"

namespace imucal {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

/// What a sample measures. Units are fixed per kind: accel m/s², gyro rad/s, mag gauss.
/// Raw-count inputs (imu_tk) keep counts; the calibration then maps counts to the target unit.
enum class SensorKind : std::uint8_t { kAccel = 0, kGyro = 1, kMag = 2 };

/// "accel", "gyro", "mag" (the names used in JSON and on the command line).
IMUCAL_EXPORT std::string_view to_string(SensorKind kind);
/// Inverse of to_string(SensorKind); std::nullopt for an unknown name.
IMUCAL_EXPORT std::optional<SensorKind> sensor_kind_from_string(std::string_view name);

/// The units of raw readings imucal tells apart; kOther for any other text (no SI check
/// applies to it). Options and results keep the text ("m/s^2", ...); compare these instead.
enum class Unit : std::uint8_t { kOther, kMps2, kRadps, kGauss, kCounts };

/// "m/s^2", "rad/s", "gauss", "counts"; "" for kOther.
IMUCAL_EXPORT std::string_view to_string(Unit unit);
/// Inverse of to_string(Unit); kOther for any other name.
IMUCAL_EXPORT Unit unit_from_string(std::string_view name);
/// m/s², rad/s or gauss: a unit the firmware checks and impossible-reading limits speak of.
constexpr bool is_si(Unit u) { return u == Unit::kMps2 || u == Unit::kRadps || u == Unit::kGauss; }

/// One physical sensor: its kind and the instance number the source gave it (0 first).
struct SensorId {
  SensorKind kind = SensorKind::kAccel;
  int instance = 0;
  friend bool operator==(const SensorId&, const SensorId&) = default;
};

/// One reading of one sensor.
struct Sample {
  std::int64_t t_us = 0;  ///< time of the reading, µs (boot-relative or as the source gives it)
  SensorId id;            ///< which sensor
  Vec3 value = Vec3::Zero();  ///< reading in the sensor frame: m/s², rad/s or gauss (or raw counts)
};

}  // namespace imucal
