#pragma once
// Synthetic calibrate-and-recover cases with known truth, shared by the recovery and the
// efficiency tests.

#include <random>
#include <string>
#include <vector>

#include "imucal/imucal.hpp"
#include "simulate.hpp"

namespace imucal::test {

struct RecoveryCase;
void PrintTo(const RecoveryCase& c, std::ostream* os);

struct RecoveryCase {
  std::string name;
  SensorKind kind = SensorKind::kAccel;
  std::string model;
  Affine truth;            // in the model's canonical form (so native truth is exact)
  std::vector<Vec3> dirs;  // accel poses (unit specific-force directions)
  std::size_t count = 0;   // samples per pose (accel) or samples (mag)
  double sigma = 0;        // per-axis noise of one raw sample
  double target = 0;       // g or field, in target units
};

inline void PrintTo(const RecoveryCase& c, std::ostream* os) { *os << c.name; }

inline Affine canonical(const std::string& model, Affine a) {
  if (model == "diag_k") a.M = Mat3(a.M.diagonal().asDiagonal());
  if (model == "misalign") a.M = Mat3(a.M.triangularView<Eigen::Upper>());
  if (model == "ellipsoid") a.M = Mat3(0.5 * (a.M + a.M.transpose()));
  return a;
}

inline Expected<SensorResult> run_case(const Registry& reg, const RecoveryCase& c, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  if (c.kind == SensorKind::kAccel) {
    auto pts = sim::simulate_feature_points(c.truth, c.dirs, c.target, c.sigma, c.count, rng);
    AccelTaskOptions o;
    o.model = c.model;
    o.gravity_mps2 = c.target;
    return calibrate_accel_points(reg, pts, o);
  }
  auto v = sim::simulate_mag_sphere(c.truth, c.count, c.target, c.sigma, rng);
  MagTaskOptions o;
  o.model = c.model;
  o.field_gauss = c.target;
  return calibrate_mag_vectors(reg, v, o);
}

/// Cramér–Rao bound of the native parameters at the truth, computed here independently of the
/// solvers: Fisher information Σ JᵢᵀJᵢ / var(rᵢ) with rᵢ = |M(x̄ᵢ + b)| − t, Jacobians by
/// central differences of the model's equation, var(rᵢ) = σ_mean² |Mᵀuᵢ|².
inline Eigen::MatrixXd cramer_rao(const SensorModel& m, const RecoveryCase& c) {
  const std::vector<double> p = m.from_affine(c.truth);
  const int n = m.num_params();
  std::vector<Vec3> dirs = c.dirs;
  double per_point_sigma = c.sigma / std::sqrt(static_cast<double>(c.count));
  double scale = 1.0;
  if (c.kind == SensorKind::kMag) {
    dirs = sim::sphere_directions(20000);  // the expected information of uniform directions
    per_point_sigma = c.sigma;
    scale = static_cast<double>(c.count) / 20000.0;
  }
  auto r = [&](const std::vector<double>& q, const Vec3& x) {
    const Affine a = m.affine(q.data());
    return (a.M * (x + a.b)).norm() - c.target;
  };
  Eigen::MatrixXd F = Eigen::MatrixXd::Zero(n, n);
  const Mat3 Minv = c.truth.M.inverse();
  for (const Vec3& d : dirs) {
    const Vec3 u = d.normalized();
    const Vec3 x = Minv * (c.target * u) - c.truth.b;
    Eigen::VectorXd J(n);
    for (int k = 0; k < n; ++k) {
      const double h = 1e-6 * std::max(1.0, std::abs(p[k]));
      std::vector<double> pp = p, pm = p;
      pp[k] += h;
      pm[k] -= h;
      J(k) = (r(pp, x) - r(pm, x)) / (2 * h);
    }
    const double var = std::pow(per_point_sigma * (c.truth.M.transpose() * u).norm(), 2);
    F += J * J.transpose() / var;
  }
  F *= scale;
  return F.inverse();
}

inline std::vector<RecoveryCase> recovery_cases() {
  const sim::Truth t = sim::example_truth();
  std::vector<RecoveryCase> v;
  for (double s : {0.005, 0.02, 0.08}) {
    v.push_back({"accel_diag_k_course_poses_sigma" + std::to_string(s), SensorKind::kAccel, "diag_k",
                 canonical("diag_k", t.accel), sim::course_directions(), 300, s, 9.80665});
    v.push_back({"accel_misalign_24_poses_sigma" + std::to_string(s), SensorKind::kAccel, "misalign",
                 canonical("misalign", t.accel), sim::sphere_directions(24), 300, s, 9.80665});
  }
  for (double s : {0.001, 0.004, 0.016}) {
    v.push_back({"mag_ellipsoid_sigma" + std::to_string(s), SensorKind::kMag, "ellipsoid",
                 canonical("ellipsoid", t.mag), {}, 3000, s, 0.5});
    v.push_back({"mag_diag_k_sigma" + std::to_string(s), SensorKind::kMag, "diag_k", canonical("diag_k", t.mag), {},
                 3000, s, 0.5});
  }
  return v;
}

}  // namespace imucal::test
