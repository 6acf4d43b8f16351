// plugin::Dual, the automatic differentiation of model plugins: derivatives of an expression
// using every operation equal the ones worked out by hand.
#include <gtest/gtest.h>

#include "imucal/plugin/model_adapter.hpp"

namespace imucal::plugin {
namespace {

TEST(Dual, DerivativesOfEveryOperation) {
  using D = Dual<2>;
  const double x0 = 0.7, y0 = 1.9;
  const D x(x0, 0), y(y0, 1);
  const D f = sin(x) * y / sqrt(x + y) + exp(x) - log(y) + cos(y) * 2.0 - abs(-x) * x;
  const double s = std::sqrt(x0 + y0);
  const double fx = std::cos(x0) * y0 / s - std::sin(x0) * y0 / (2 * s * s * s) + std::exp(x0) - 2 * x0;
  const double fy = std::sin(x0) / s - std::sin(x0) * y0 / (2 * s * s * s) - 1 / y0 - 2 * std::sin(y0);
  EXPECT_NEAR(f.a, std::sin(x0) * y0 / s + std::exp(x0) - std::log(y0) + 2 * std::cos(y0) - x0 * x0, 1e-14);
  EXPECT_NEAR(f.v(0), fx, 1e-13);
  EXPECT_NEAR(f.v(1), fy, 1e-13);
}

struct Rotated {
  template <class T>
  static void affine(const T* p, Eigen::Matrix<T, 3, 3>& M, Eigen::Matrix<T, 3, 1>& b) {
    M << cos(p[0]), -sin(p[0]), T(0.0), sin(p[0]), cos(p[0]), T(0.0), T(0.0), T(0.0), T(1.0) + p[1];
    b << p[1] * p[1], T(0.0), T(0.0);
  }
};

class RotatedModel final : public ModelAdapter<Rotated, 2> {
 public:
  std::string name() const override { return "rotated"; }
  std::string equation() const override { return ""; }
  std::string observability() const override { return ""; }
  std::vector<std::string> param_names() const override { return {"a", "s"}; }
  std::vector<double> from_affine(const Affine&) const override { return {0, 0}; }
  std::vector<std::vector<double>> test_instances() const override { return {{0, 0}}; }
};

TEST(Dual, ModelAdapterJacobianMatchesTheHandDerivative) {
  RotatedModel m;
  const double p[2] = {0.3, 0.2};
  AffineJacobian jac;
  const Affine a = m.affine_jacobian(p, &jac);
  EXPECT_NEAR(a.M(0, 1), -std::sin(0.3), 1e-15);
  EXPECT_NEAR(jac.dM[0](0, 0), -std::sin(0.3), 1e-15);
  EXPECT_NEAR(jac.dM[0](1, 0), std::cos(0.3), 1e-15);
  EXPECT_NEAR(jac.dM[1](2, 2), 1.0, 1e-15);
  EXPECT_NEAR(jac.db[1](0), 2 * 0.2, 1e-15);
  EXPECT_EQ(jac.db[0](0), 0.0);
}

}  // namespace
}  // namespace imucal::plugin
