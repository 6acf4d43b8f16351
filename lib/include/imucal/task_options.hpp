#pragma once
/// @file task_options.hpp
/// What a calibration task fits and to which target.

#include <optional>
#include <string>

#include "imucal/export.hpp"
#include "imucal/firmware_params.hpp"
#include "imucal/solver.hpp"
#include "imucal/static_detector.hpp"

namespace imucal {

/// Standard gravity, m/s² (the default accelerometer target; the course uses 9.8).
inline constexpr double kStandardGravity_mps2 = 9.80665;

/// Where the initial guess comes from.
enum class InitialGuess {
  kAuto,    ///< course_lm on near-SI data: the course's p_init; otherwise from the data
  kData,    ///< algebraic ellipsoid/sphere fit of the data (copes with raw counts)
  kCourse,  ///< the course's p_init: k = 1, b = 0.1 (accel) or 0.01 (mag)
};

struct AccelTaskOptions {
  std::string model = "diag_k";
  std::string solver = "ceres_lm";
  double gravity_mps2 = kStandardGravity_mps2;  ///< target magnitude (1 = the course's analysis experiment)
  InitialGuess initial = InitialGuess::kAuto;
  SolverOptions solver_options;
  StaticOptions static_options;
  std::optional<FirmwareCalibration> decalibrate;  ///< undo this before fitting
  std::string raw_unit = "m/s^2";
  /// Unit of the gyro samples, "rad/s" or "counts" (sets which readings are impossible).
  std::string gyro_unit = "rad/s";
  std::string target_source;  ///< recorded as target.source; empty: "default" or "user"
  IMUCAL_EXPORT bool is_valid(std::string* why) const;
  Unit raw_unit_kind() const { return unit_from_string(raw_unit); }
  Unit gyro_unit_kind() const { return unit_from_string(gyro_unit); }
};

struct MagTaskOptions {
  std::string model = "ellipsoid";
  std::string solver = "ceres_lm";
  /// Field magnitude to fit to, gauss; nullopt: divide by the mean norm and fit to 1 (course).
  std::optional<double> field_gauss;
  InitialGuess initial = InitialGuess::kAuto;
  SolverOptions solver_options;
  std::optional<FirmwareCalibration> decalibrate;
  std::string raw_unit = "gauss";
  std::string target_source;  ///< recorded as target.source; empty: "user" or "normalized"
  IMUCAL_EXPORT bool is_valid(std::string* why) const;
  Unit raw_unit_kind() const { return unit_from_string(raw_unit); }
};

}  // namespace imucal
