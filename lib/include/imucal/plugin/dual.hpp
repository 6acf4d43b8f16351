#pragma once
/// @file plugin/dual.hpp
/// A value with its derivatives by N parameters (forward-mode automatic differentiation), so
/// that a model plugin is written once, as its equation, and gets exact Jacobians. Needs only
/// Eigen (no Ceres): outside plugins build against the installed headers alone.

#include <cmath>

#include <Eigen/Core>

namespace imucal::plugin {

template <int N>
struct Dual {
  using Grad = Eigen::Matrix<double, N, 1>;
  double a = 0;                ///< the value
  Grad v = Grad::Zero();       ///< d value / d parameter k
  Dual() = default;
  Dual(double x) : a(x) {}     // NOLINT: constants mix with duals as in the equation
  Dual(double x, int k) : a(x) { v(k) = 1; }  ///< parameter k itself
  Dual(double x, const Grad& g) : a(x), v(g) {}
  Dual& operator+=(const Dual& o) { return *this = *this + o; }
  Dual& operator-=(const Dual& o) { return *this = *this - o; }
  Dual& operator*=(const Dual& o) { return *this = *this * o; }
  Dual& operator/=(const Dual& o) { return *this = *this / o; }
  friend Dual operator+(const Dual& x, const Dual& y) { return {x.a + y.a, x.v + y.v}; }
  friend Dual operator-(const Dual& x, const Dual& y) { return {x.a - y.a, x.v - y.v}; }
  friend Dual operator-(const Dual& x) { return {-x.a, -x.v}; }
  friend Dual operator*(const Dual& x, const Dual& y) { return {x.a * y.a, x.v * y.a + y.v * x.a}; }
  friend Dual operator/(const Dual& x, const Dual& y) { return {x.a / y.a, (x.v * y.a - y.v * x.a) / (y.a * y.a)}; }
  friend bool operator<(const Dual& x, const Dual& y) { return x.a < y.a; }
  friend bool operator>(const Dual& x, const Dual& y) { return x.a > y.a; }
  friend bool operator==(const Dual& x, const Dual& y) { return x.a == y.a; }
  friend Dual sqrt(const Dual& x) {
    const double s = std::sqrt(x.a);
    return {s, x.v / (2 * s)};
  }
  friend Dual sin(const Dual& x) { return {std::sin(x.a), x.v * std::cos(x.a)}; }
  friend Dual cos(const Dual& x) { return {std::cos(x.a), -x.v * std::sin(x.a)}; }
  friend Dual exp(const Dual& x) {
    const double e = std::exp(x.a);
    return {e, x.v * e};
  }
  friend Dual log(const Dual& x) { return {std::log(x.a), x.v / x.a}; }
  friend Dual abs(const Dual& x) { return x.a < 0 ? -x : x; }
};

}  // namespace imucal::plugin

namespace Eigen {
// What Eigen needs to build matrices of duals (as Ceres declares for its Jet).
template <int N>
struct NumTraits<imucal::plugin::Dual<N>> : NumTraits<double> {
  using Real = imucal::plugin::Dual<N>;
  using NonInteger = imucal::plugin::Dual<N>;
  using Nested = imucal::plugin::Dual<N>;
  using Literal = imucal::plugin::Dual<N>;
  enum { IsComplex = 0, IsInteger = 0, IsSigned = 1, RequireInitialization = 1, ReadCost = 1, AddCost = 1 + N, MulCost = 1 + 2 * N };
};
}  // namespace Eigen
