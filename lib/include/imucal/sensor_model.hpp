#pragma once
/// @file sensor_model.hpp
/// The sensor-model plugin seam. Every model reduces to the affine form
/// \f$ c = M\,(r + b) \f$ (the course's sign: b is added), so exporters and host programs
/// never need the model itself.

#include <string>
#include <vector>

#include "imucal/export.hpp"
#include "imucal/types.hpp"

namespace imucal {

/// The canonical calibration: calibrated = M · (raw + b).
struct Affine {
  Mat3 M = Mat3::Identity();  ///< maps offset-corrected raw to calibrated units
  Vec3 b = Vec3::Zero();      ///< added to raw, raw units
  Vec3 apply(const Vec3& raw) const { return M * (raw + b); }
  /// raw = M⁻¹ · calibrated − b.
  Vec3 invert(const Vec3& calibrated) const { return M.inverse() * calibrated - b; }
};

/// Derivatives of the affine form with respect to each native parameter.
struct AffineJacobian {
  std::vector<Mat3> dM;  ///< ∂M/∂p_k, one per parameter
  std::vector<Vec3> db;  ///< ∂b/∂p_k, one per parameter
};

/// A parameterised error model. Native parameters: all zero is the identity.
class IMUCAL_EXPORT SensorModel {
 public:
  virtual ~SensorModel();
  /// Stable name used on the command line and in JSON ("diag_k", "misalign", "ellipsoid").
  virtual std::string name() const = 0;
  /// The equation and parameter order, for reports.
  virtual std::string equation() const = 0;
  /// What a magnitude cost can and cannot see with this model.
  virtual std::string observability() const = 0;
  virtual int num_params() const = 0;
  virtual std::vector<std::string> param_names() const = 0;
  /// Affine form at native parameters p (num_params() values).
  virtual Affine affine(const double* p) const = 0;
  /// Affine form and its derivatives at p.
  virtual Affine affine_jacobian(const double* p, AffineJacobian* jac) const = 0;
  /// Native parameters with the same magnitude behaviour as `a` (same MᵀM and b), projected
  /// onto what the model can represent (diag_k keeps the diagonal).
  virtual std::vector<double> from_affine(const Affine& a) const = 0;
  /// Added to the native parameters to get the course's parameter vector (k = 1 + s, ...).
  virtual std::vector<double> course_offset() const;
  /// False for models that a magnitude fit cannot determine (the gyroscope's, fitted from
  /// rotations by calibrate_gyro): the accelerometer and magnetometer tasks refuse them.
  virtual bool magnitude_model() const { return true; }
  /// Distinct orientations a magnitude fit of this model needs (its identifiable count).
  virtual int min_orientations() const { return num_params(); }
  /// Parameter vectors that exercise the model (for the contract tests).
  virtual std::vector<std::vector<double>> test_instances() const = 0;
  /// False (with the reason) when p is not a usable calibration (non-finite, M singular or
  /// with a non-positive diagonal, not positive definite where the model requires it).
  virtual bool is_valid(const double* p, std::string* why) const;

  /// calibrated = M(p)·(raw + b(p)), with ∂calibrated/∂p (3×N, row-major) when `jac_3xn`.
  Vec3 apply(const double* p, const Vec3& raw, double* jac_3xn = nullptr) const;
};

}  // namespace imucal
