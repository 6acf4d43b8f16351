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
struct Calibration {
  SensorId sensor;
  std::string model;                     ///< model name ("diag_k", ...)
  std::string solver;                    ///< solver name ("ceres_lm", ...)
  std::vector<std::string> param_names;  ///< native parameter names, model order
  std::vector<double> params;            ///< native parameters (in the space solved, see `normalized`)
  std::vector<double> sigma;             ///< 1σ of each native parameter
  Eigen::MatrixXd covariance;            ///< of the native parameters
  Affine affine;                         ///< canonical form in the input's raw units
  std::string raw_unit;                  ///< unit of raw readings ("m/s^2", "gauss", "counts")
  std::string calibrated_unit;           ///< unit of calibrated readings ("m/s^2", "normalized")
  /// True when the fit ran on data divided by `normalization` (the course's magnetometer
  /// step); native params then live in that normalised space, the affine form does not.
  bool normalized = false;
  double normalization = 1.0;

  Vec3 apply(const Vec3& raw) const { return affine.apply(raw); }
  Vec3 invert(const Vec3& calibrated) const { return affine.invert(calibrated); }
};

}  // namespace imucal
