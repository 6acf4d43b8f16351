#pragma once
// One finite-difference Jacobian for the places that differentiate model arithmetic with
// respect to the parameters (the noise-bias map, direction errors, the information of a pose).

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <vector>

namespace imucal::detail {

/// The step for a parameter of value `pk`: 1e-7, relative for |pk| > 1 (absolute below).
inline double jacobian_step(double pk) { return 1e-7 * std::max(1.0, std::abs(pk)); }

/// Central differences of f at p: column k is (f(p + h e_k) - f(p - h e_k)) / (2h), h =
/// jacobian_step(p[k]). f maps the parameters to an Eigen vector of a fixed size.
template <class F>
Eigen::MatrixXd numeric_jacobian(F&& f, const std::vector<double>& p) {
  const int n = static_cast<int>(p.size());
  Eigen::MatrixXd J;
  for (int k = 0; k < n; ++k) {
    std::vector<double> pp = p, pm = p;
    const double h = jacobian_step(p[k]);
    pp[k] += h;
    pm[k] -= h;
    const Eigen::VectorXd fp = f(pp), fm = f(pm);
    if (k == 0) J.resize(fp.size(), n);
    J.col(k) = (fp - fm) / (2 * h);
  }
  return J;
}

}  // namespace imucal::detail
