// The flight fit's Huber solve by reweighted moments (see flight_mag_solve.hpp).

#include "fit/flight_mag_solve.hpp"

#include <cmath>
#include <ceres/ceres.h>
#include <Eigen/Eigenvalues>

namespace imucal::detail {

namespace {

constexpr int kP = kFlightParams;
using MatP = Eigen::Matrix<double, kP, kP>;
using VecP = Eigen::Matrix<double, kP, 1>;

// θ' = (N00 N11 N22 N01 N02 N12, q0 q1 q2, b0 b1 b2), N = M⁻¹, q = N·k: raw = N·e − q·u − b.
template <class T>
void to_linear(const T* p, T* lin) {
  const T a = T(1) + p[3], d = T(1) + p[4], g = T(1) + p[5], b = p[6], c = p[7], h = p[8];
  // The inverse of the symmetric [[a b c] [b d h] [c h g]] by its cofactors.
  const T c00 = d * g - h * h, c01 = c * h - b * g, c02 = b * h - c * d, c11 = a * g - c * c, c12 = b * c - a * h, c22 = a * d - b * b;
  const T det = a * c00 + b * c01 + c * c02;
  const T n00 = c00 / det, n11 = c11 / det, n22 = c22 / det, n01 = c01 / det, n02 = c02 / det, n12 = c12 / det;
  lin[0] = n00, lin[1] = n11, lin[2] = n22, lin[3] = n01, lin[4] = n02, lin[5] = n12;
  lin[6] = n00 * p[9] + n01 * p[10] + n02 * p[11];
  lin[7] = n01 * p[9] + n11 * p[10] + n12 * p[11];
  lin[8] = n02 * p[9] + n12 * p[10] + n22 * p[11];
  lin[9] = p[0], lin[10] = p[1], lin[11] = p[2];
}

// Row r of the prediction's Jacobian in θ': entry j is sign·z[c] with z = (e0, e1, e2, u, 1).
struct Entry {
  int c;  // -1: zero
  double sign;
};
constexpr Entry kNo{-1, 0};
constexpr Entry kJ[3][kP] = {
    {{0, 1}, kNo, kNo, {1, 1}, {2, 1}, kNo, {3, -1}, kNo, kNo, {4, -1}, kNo, kNo},
    {kNo, {1, 1}, kNo, {0, 1}, kNo, {2, 1}, kNo, {3, -1}, kNo, kNo, {4, -1}, kNo},
    {kNo, kNo, {2, 1}, kNo, {0, 1}, {1, 1}, kNo, kNo, {3, -1}, kNo, kNo, {4, -1}},
};

// One pass at θ': Huber weights of the residuals, and the weighted moments they define.
struct Moments {
  double zz[5][5] = {};  // Σ w z zᵀ
  double rz[3][5] = {};  // Σ w raw zᵀ
  double raw_ss = 0;     // Σ w |raw|²
  double huber = 0;      // Σ ½ρ(|r|²)
  double weighted_ss = 0;
};

Moments pass(std::span<const FlightPoint> pts, const double* lin, double h) {
  Moments m;
  const double h2 = h * h;
  for (const FlightPoint& f : pts) {
    const double e0 = f.expected.x(), e1 = f.expected.y(), e2 = f.expected.z(), u = f.current_a;
    const double r0 = lin[0] * e0 + lin[3] * e1 + lin[4] * e2 - lin[6] * u - lin[9] - f.raw.x();
    const double r1 = lin[3] * e0 + lin[1] * e1 + lin[5] * e2 - lin[7] * u - lin[10] - f.raw.y();
    const double r2 = lin[4] * e0 + lin[5] * e1 + lin[2] * e2 - lin[8] * u - lin[11] - f.raw.z();
    const double n2 = r0 * r0 + r1 * r1 + r2 * r2;
    double w = 1;
    if (n2 <= h2) {
      m.huber += 0.5 * n2;
    } else {
      const double n = std::sqrt(n2);
      w = h / n;
      m.huber += h * n - 0.5 * h2;
    }
    m.weighted_ss += w * n2;
    m.raw_ss += w * f.raw.squaredNorm();
    const double z[5] = {e0, e1, e2, u, 1.0};
    const double raw[3] = {f.raw.x(), f.raw.y(), f.raw.z()};
    for (int a = 0; a < 5; ++a) {
      const double wz = w * z[a];
      for (int b = a; b < 5; ++b) m.zz[a][b] += wz * z[b];
      for (int r = 0; r < 3; ++r) m.rz[r][a] += wz * raw[r];
    }
  }
  for (int a = 0; a < 5; ++a)
    for (int b = 0; b < a; ++b) m.zz[a][b] = m.zz[b][a];
  return m;
}

// Σ w J'ᵀJ' and Σ w J'ᵀraw in θ'.
void normal_equations(const Moments& m, MatP* A, VecP* g) {
  A->setZero(), g->setZero();
  for (int r = 0; r < 3; ++r)
    for (int j = 0; j < kP; ++j) {
      const Entry ej = kJ[r][j];
      if (ej.c < 0) continue;
      (*g)[j] += ej.sign * m.rz[r][ej.c];
      for (int k = 0; k < kP; ++k) {
        const Entry ek = kJ[r][k];
        if (ek.c >= 0) (*A)(j, k) += ej.sign * ek.sign * m.zz[ej.c][ek.c];
      }
    }
}

// ∂θ'/∂θ at p.
MatP linear_jacobian(const FlightParams& p) {
  using Jet = ceres::Jet<double, kP>;
  Jet x[kP], lin[kP];
  for (int i = 0; i < kP; ++i) x[i] = Jet(p[static_cast<std::size_t>(i)], i);
  to_linear(x, lin);
  MatP G;
  for (int i = 0; i < kP; ++i) G.row(i) = lin[i].v.transpose();
  return G;
}

// The weighted least squares of fixed weights as 12 residuals: ‖W·θ'(p) − c‖² equals
// θ'ᵀAθ' − 2gᵀθ' up to a constant (A = Σ w J'ᵀJ' factored by its scaled eigen-decomposition,
// directions the points do not see dropped: the cost does not depend on them).
struct ReducedCost {
  MatP W;
  VecP c;
  double rest = 0;  // √ of the cost no parameter can remove, so Ceres' relative tolerances see the whole cost
  template <class T>
  bool operator()(const T* p, T* res) const {
    T lin[kP];
    to_linear(p, lin);
    for (int k = 0; k < kP; ++k) {
      T s = T(-c[k]);
      for (int j = 0; j < kP; ++j) s += W(k, j) * lin[j];
      res[k] = s;
    }
    res[kP] = T(rest);
    return true;
  }
};

ReducedCost reduce(const Moments& m) {
  MatP A;
  VecP g;
  normal_equations(m, &A, &g);
  VecP d;  // Jacobi scaling: the columns differ by the current's range
  for (int j = 0; j < kP; ++j) d[j] = A(j, j) > 0 ? 1 / std::sqrt(A(j, j)) : 1.0;
  const MatP As = d.asDiagonal() * A * d.asDiagonal();
  Eigen::SelfAdjointEigenSolver<MatP> es(As);
  const double top = es.eigenvalues().maxCoeff();
  ReducedCost rc{MatP::Zero(), VecP::Zero(), 0};
  double removable = 0;  // Σ (vᵀDg)²/λ: what the parameters can take off Σ w|raw|²
  for (int k = 0; k < kP; ++k) {
    const double l = es.eigenvalues()[k];
    if (!(l > 1e-13 * top)) continue;
    const VecP v = es.eigenvectors().col(k);
    // With x = D⁻¹θ' the cost is xᵀ(DAD)x − 2(Dg)ᵀx: the row is √λ·vᵀ·D⁻¹ (it maps θ').
    rc.W.row(k) = std::sqrt(l) * (v.array() / d.array()).matrix().transpose();
    rc.c[k] = v.dot((d.array() * g.array()).matrix()) / std::sqrt(l);
    removable += rc.c[k] * rc.c[k];
  }
  rc.rest = std::sqrt(std::max(0.0, m.raw_ss - removable));
  return rc;
}

// A weak pull of the free terms towards `start` (residual (θ − start)/σ, σ per parameter).
struct PriorCost {
  FlightParams start, inv_sigma;
  template <class T>
  bool operator()(const T* p, T* res) const {
    for (int i = 0; i < kP; ++i) res[i] = (p[i] - T(start[static_cast<std::size_t>(i)])) * inv_sigma[static_cast<std::size_t>(i)];
    return true;
  }
};

FlightParams solve_weighted(const Moments& m, const FlightMask& free, const FlightParams& from, const FlightPrior* prior, bool* ok) {
  FlightParams p = from;
  ceres::Problem problem;
  problem.AddResidualBlock(new ceres::AutoDiffCostFunction<ReducedCost, kP + 1, kP>(new ReducedCost(reduce(m))), nullptr, p.data());
  if (prior) problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PriorCost, kP, kP>(new PriorCost{prior->start, prior->inv_sigma}), nullptr, p.data());
  std::vector<int> held;
  for (int i = 0; i < kP; ++i)
    if (!free[static_cast<std::size_t>(i)]) held.push_back(i);
  if (held.size() == static_cast<std::size_t>(kP)) return p;
  if (!held.empty()) problem.SetManifold(p.data(), new ceres::SubsetManifold(kP, held));
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = 100;
  so.function_tolerance = 1e-15, so.gradient_tolerance = 1e-18, so.parameter_tolerance = 1e-15;
  so.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  if (!summary.IsSolutionUsable()) *ok = false;
  return summary.IsSolutionUsable() ? p : from;
}

}  // namespace

Vec3 flight_predict_raw(const FlightParams& p, const FlightPoint& f) {
  double lin[kP];
  to_linear(p.data(), lin);
  const double e0 = f.expected.x(), e1 = f.expected.y(), e2 = f.expected.z(), u = f.current_a;
  return Vec3(lin[0] * e0 + lin[3] * e1 + lin[4] * e2 - lin[6] * u - lin[9], lin[3] * e0 + lin[1] * e1 + lin[5] * e2 - lin[7] * u - lin[10],
              lin[4] * e0 + lin[5] * e1 + lin[2] * e2 - lin[8] * u - lin[11]);
}

double prior_cost(const FlightPrior* prior, const FlightParams& p) {
  if (!prior) return 0;
  double c = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double r = (p[i] - prior->start[i]) * prior->inv_sigma[i];
    c += 0.5 * r * r;
  }
  return c;
}

FlightFit solve_flight_huber(std::span<const FlightPoint> pts, const FlightMask& free, double huber_gauss, const FlightParams& start,
                             const FlightPrior* prior) {
  const double per = 1.0 / static_cast<double>(std::max<std::size_t>(pts.size(), 1));
  FlightFit fit;
  fit.p = start;
  double lin[kP];
  to_linear(fit.p.data(), lin);
  Moments m = pass(pts, lin, huber_gauss);
  fit.cost_history.push_back(m.huber * per);
  if (!std::isfinite(m.huber)) return fit;  // a non-finite reading or start: not converged
  constexpr int kMaxPasses = 100;
  for (int it = 0; it < kMaxPasses; ++it) {
    bool ok = true;
    const FlightParams next = solve_weighted(m, free, fit.p, prior, &ok);
    if (!ok) break;  // Ceres found no usable step: not converged
    to_linear(next.data(), lin);
    const Moments mn = pass(pts, lin, huber_gauss);
    if (!std::isfinite(mn.huber)) break;
    // Each pass minimises a quadratic bound of the Huber cost that touches it at the last point,
    // so the cost cannot rise but by rounding: then the last point is the minimum.
    const double before = m.huber + prior_cost(prior, fit.p), after = mn.huber + prior_cost(prior, next);
    if (!(after <= before)) {
      fit.converged = true;
      break;
    }
    ++fit.iterations;
    const double gain = before - after;
    fit.p = next, m = mn;
    fit.cost_history.push_back(m.huber * per);
    if (gain <= 1e-13 * after) {
      fit.converged = true;
      break;
    }
  }
  fit.cost = m.huber * per;

  return fit;
}

FlightInformation flight_information(std::span<const FlightPoint> pts, const FlightParams& p, double huber_gauss) {
  double lin[kP];
  to_linear(p.data(), lin);
  const Moments m = pass(pts, lin, huber_gauss);
  MatP A;
  VecP g;
  normal_equations(m, &A, &g);
  const MatP G = linear_jacobian(p);
  return {G.transpose() * A * G, m.weighted_ss};
}

}  // namespace imucal::detail
