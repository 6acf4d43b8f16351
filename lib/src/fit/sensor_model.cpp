#include "imucal/sensor_model.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>

namespace imucal {

SensorModel::~SensorModel() = default;

std::vector<double> SensorModel::course_offset() const {
  return std::vector<double>(static_cast<std::size_t>(num_params()), 0.0);
}

bool SensorModel::is_valid(const double* p, std::string* why) const {
  for (int k = 0; k < num_params(); ++k) {
    if (!std::isfinite(p[k])) {
      if (why) *why = "parameter " + param_names()[k] + " is not finite";
      return false;
    }
  }
  const Affine a = affine(p);
  if (a.M.diagonal().minCoeff() <= 0) {
    if (why) *why = "a scale factor is not positive (axis inverted or sensor rotated?)";
    return false;
  }
  if (!(std::abs(a.M.determinant()) > 0)) {
    if (why) *why = "the calibration matrix is singular";
    return false;
  }
  return true;
}

Vec3 SensorModel::apply(const double* p, const Vec3& raw, double* jac_3xn) const {
  if (jac_3xn == nullptr) return affine(p).apply(raw);
  AffineJacobian jac;
  const Affine a = affine_jacobian(p, &jac);
  const Vec3 xb = raw + a.b;
  const int n = num_params();
  for (int k = 0; k < n; ++k) {
    const Vec3 d = jac.dM[k] * xb + a.M * jac.db[k];
    for (int r = 0; r < 3; ++r) jac_3xn[r * n + k] = d(r);
  }
  return a.M * xb;
}

}  // namespace imucal
