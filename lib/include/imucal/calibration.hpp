#pragma once
/// @file calibration.hpp
/// A calibration result: native parameters with their covariance next to the canonical form.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "imucal/export.hpp"
#include "imucal/sensor_model.hpp"
#include "imucal/types.hpp"

namespace imucal {

/// calibrated = M · (raw + b), plus what produced it. Self-contained: no model plugin needed.
/// How the firmware turns a calibrated reading, still in the sensor's own axes, into the body
/// frame: PX4's CAL_MAGn_ROT (SENS_BOARD_ROT for an internal compass) with SENS_BOARD_*_OFF,
/// ArduPilot's COMPASS_ORIENTn (AHRS_ORIENTATION for an internal compass). Identity when the raw
/// readings are in the body frame already (ArduPilot's DataFlash MAG, a CSV).
struct SensorFrame {
  Mat3 body_from_raw = Mat3::Identity();
  std::string source;  ///< the parameters it comes from ("PX4 CAL_MAG1_ROT = 4"); empty for identity
  bool identity() const { return body_from_raw == Mat3::Identity(); }
};

struct Calibration {
  SensorId sensor;
  std::string model;                     ///< model name ("diag_k", ...)
  std::string solver;                    ///< solver name ("ceres_lm", ...)
  std::vector<std::string> param_names;  ///< native parameter names, model order
  std::vector<double> params;            ///< native parameters (in the space solved, see `normalized`)
  std::vector<double> sigma;             ///< 1σ of each native parameter
  Eigen::MatrixXd covariance;            ///< of the native parameters
  Affine affine;                         ///< canonical form in the input's raw units (and axes)
  SensorFrame frame;                     ///< body = frame.body_from_raw · affine.apply(raw)
  std::string raw_unit;                  ///< unit of raw readings ("m/s^2", "gauss", "counts")
  std::string calibrated_unit;           ///< unit of calibrated readings ("m/s^2", "normalized")
  /// True when the fit ran on data divided by `normalization` (the course's magnetometer
  /// step); native params then live in that normalised space, the affine form does not.
  bool normalized = false;
  double normalization = 1.0;

  Unit raw_unit_kind() const { return unit_from_string(raw_unit); }
  Vec3 apply(const Vec3& raw) const { return affine.apply(raw); }
  Vec3 invert(const Vec3& calibrated) const { return affine.invert(calibrated); }
};

/// One parameter as the text output shows it: in the units of the affine form's M and b.
struct ParamView {
  std::string name;   ///< native name, or the M entry it becomes ("kx" = M_xx for raw counts)
  double value = 0;   ///< in `unit`
  double sigma = 0;   ///< 1σ, in `unit`
  std::string unit;   ///< "m/s^2", "gauss", "counts", "m/s^2 per count"; empty: dimensionless
};

/// The native parameters in the units of `affine`: offsets in the raw unit (a normalized fit's
/// offsets times `normalization`), scale terms dimensionless where raw and calibrated units
/// agree and as the M entry they make otherwise (raw counts).
IMUCAL_EXPORT std::vector<ParamView> display_params(const Calibration& c);
/// What the names of display_params() mean and how they make M, in one line:
/// "s = M_ii - 1, dimensionless; b in m/s^2".
IMUCAL_EXPORT std::string display_params_legend(const Calibration& c);
/// The unit of M's entries: empty (dimensionless), "1/gauss" (normalized), "m/s^2 per count".
IMUCAL_EXPORT std::string matrix_unit(const Calibration& c);

}  // namespace imucal
