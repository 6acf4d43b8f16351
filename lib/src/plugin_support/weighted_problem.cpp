#include "imucal/plugin/weighted_problem.hpp"

#include "detail/parallel.hpp"
#include "detail/robust_stats.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <thread>

namespace imucal::plugin {

double robust_rho(const RobustSpec& spec, double s) {
  const double c2 = spec.scale * spec.scale;
  switch (spec.loss) {
    case RobustLoss::kNone: return s;
    case RobustLoss::kHuber: return s <= c2 ? s : 2 * spec.scale * std::sqrt(s) - c2;
    case RobustLoss::kCauchy: return c2 * std::log1p(s / c2);
  }
  return s;
}

double robust_weight(const RobustSpec& spec, double s) {
  const double c2 = spec.scale * spec.scale;
  switch (spec.loss) {
    case RobustLoss::kNone: return 1;
    case RobustLoss::kHuber: return s <= c2 ? 1 : spec.scale / std::sqrt(s);
    case RobustLoss::kCauchy: return 1 / (1 + s / c2);
  }
  return 1;
}

void residual_row(const Affine& a, const AffineJacobian& jac, const Vec3& x, double target,
                  double w, double* r, double* row) {
  const Vec3 xb = x + a.b;
  const Vec3 y = a.M * xb;
  const double n = y.norm();
  *r = w * (n - target);
  if (row == nullptr) return;
  const Vec3 u = n > 0 ? Vec3(y / n) : Vec3(Vec3::UnitX());
  const Vec3 Mtu = a.M.transpose() * u;
  const int np = static_cast<int>(jac.dM.size());
  for (int k = 0; k < np; ++k) {
    row[k] = w * (u.dot(jac.dM[k] * xb) + Mtu.dot(jac.db[k]));
  }
}

namespace {

double weight_of(const MagnitudeProblem& p, std::size_t i) {
  return p.weights.empty() ? 1.0 : p.weights[i];
}

}  // namespace

namespace {

// Sums of one range of points without a robust loss: the hot loop of every large fit.
// Plain arrays so that the compiler vectorises it; built for AVX2 too where the CPU has it.
struct PlainSums {
  double cost = 0;
  double Z[81] = {};  // Σ w² z zᵀ (full 9×9, row-major)
  double gamma[9] = {};
};

#if defined(__GNUC__)
// Four doubles as one value (a ymm register under AVX2, two xmm otherwise): the 45 distinct
// products of z zᵀ as blocks z[0..3]⊗z[0..3], z[0..3]⊗z[4..7], z[4..7]⊗z[4..7] and z[8]·z, so
// that the sums stay in registers instead of 81 doubles in memory updated per point.
typedef double Quad __attribute__((vector_size(32)));
#endif

// One point's weighted residual r = w·(|M·(x + b)| − target) and, when the derivative is wanted
// and defined, its 9 terms z (both paths of plain_sums, the same arithmetic).
#if defined(__GNUC__)
__attribute__((always_inline))
#endif
inline bool point_terms(const Vec3& p, double w, const double* M, const double* b, double target, bool deriv, double* r, double* z) {
  const double x0 = p.x() + b[0], x1 = p.y() + b[1], x2 = p.z() + b[2];
  const double y0 = M[0] * x0 + M[1] * x1 + M[2] * x2;
  const double y1 = M[3] * x0 + M[4] * x1 + M[5] * x2;
  const double y2 = M[6] * x0 + M[7] * x1 + M[8] * x2;
  const double n = std::sqrt(y0 * y0 + y1 * y1 + y2 * y2);
  *r = w * (n - target);
  if (!deriv || !(n > 0)) return false;
  const double f = w / n;
  z[0] = f * x0 * x0, z[1] = f * x0 * x1, z[2] = f * x0 * x2, z[3] = f * x1 * x1, z[4] = f * x1 * x2;
  z[5] = f * x2 * x2, z[6] = f * x0, z[7] = f * x1, z[8] = f * x2;
  return true;
}

#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__)
__attribute__((target_clones("avx2", "default")))
#endif
void plain_sums(const Vec3* pts, const double* weights, std::size_t lo, std::size_t hi, const double* M,
                const double* b, double target, bool deriv, PlainSums* out) {
  PlainSums q;
#if defined(__GNUC__)
  // Every entry is the same sum of the same products in the same order as the scalar loop
  // below: only where the sums are held differs.
  Quad a00[4] = {}, a01[4] = {}, a11[4] = {}, a08 = {}, a18 = {}, g0 = {}, g1 = {};
  double a88 = 0, g8 = 0, cost = 0;
  for (std::size_t i = lo; i < hi; ++i) {
    double r, z[9];
    const bool has_z = point_terms(pts[i], weights != nullptr ? weights[i] : 1.0, M, b, target, deriv, &r, z);
    cost += r * r;
    if (!has_z) continue;
    const Quad z0 = {z[0], z[1], z[2], z[3]}, z1 = {z[4], z[5], z[6], z[7]};
    for (int k = 0; k < 4; ++k) {
      a00[k] += z[k] * z0;
      a01[k] += z[k] * z1;
      a11[k] += z[4 + k] * z1;
    }
    a08 += z0 * z[8];
    a18 += z1 * z[8];
    a88 += z[8] * z[8];
    g0 += r * z0;
    g1 += r * z1;
    g8 += r * z[8];
  }
  q.cost = cost;
  for (int k = 0; k < 4; ++k) {
    for (int c = 0; c < 4; ++c) {
      q.Z[k * 9 + c] = a00[k][c];
      q.Z[k * 9 + 4 + c] = q.Z[(4 + c) * 9 + k] = a01[k][c];
      q.Z[(4 + k) * 9 + 4 + c] = a11[k][c];
    }
    q.Z[k * 9 + 8] = q.Z[8 * 9 + k] = a08[k];
    q.Z[(4 + k) * 9 + 8] = q.Z[8 * 9 + 4 + k] = a18[k];
    q.gamma[k] = g0[k];
    q.gamma[4 + k] = g1[k];
  }
  q.Z[80] = a88;
  q.gamma[8] = g8;
#else
  for (std::size_t i = lo; i < hi; ++i) {
    double r, z[9];
    const bool has_z = point_terms(pts[i], weights != nullptr ? weights[i] : 1.0, M, b, target, deriv, &r, z);
    q.cost += r * r;
    if (!has_z) continue;
    for (int a = 0; a < 9; ++a)
      for (int c = 0; c < 9; ++c) q.Z[a * 9 + c] += z[a] * z[c];
    for (int k = 0; k < 9; ++k) q.gamma[k] += r * z[k];
  }
#endif
  *out = q;
}

// H and g in the model's parameters from the sums in z (see evaluate_normal): through L, which
// maps z to the derivative by the 12 affine coordinates, and A, their derivative by the parameters.
void chain_to_params(const Mat3& M, const AffineJacobian& jac, const Eigen::Matrix<double, 9, 9>& Z,
                     const Eigen::Matrix<double, 9, 1>& gamma, Normal* out) {
  const int np = static_cast<int>(jac.dM.size());
  // Pair index of (k, j), k <= j, in z.
  static constexpr int kPair[3][3] = {{0, 1, 2}, {1, 3, 4}, {2, 4, 5}};
  Eigen::Matrix<double, 12, 9> L = Eigen::Matrix<double, 12, 9>::Zero();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) L(3 * i + j, kPair[k][j]) += M(i, k);
  L.block<3, 3>(9, 6) = M.transpose() * M;
  Eigen::MatrixXd A(12, np);
  for (int k = 0; k < np; ++k) {
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) A(3 * r + c, k) = jac.dM[k](r, c);
      A(9 + r, k) = jac.db[k](r);
    }
  }
  const Eigen::MatrixXd LA = L.transpose() * A;  // 9 x np
  out->H = LA.transpose() * Z * LA;
  out->H = 0.5 * (out->H + out->H.transpose());
  out->g = LA.transpose() * gamma;
}

}  // namespace

Normal evaluate_normal(const MagnitudeProblem& problem, const double* p, const RobustSpec& robust,
                       bool with_derivatives, unsigned threads) {
  const int np = problem.model->num_params();
  AffineJacobian jac;
  const Affine a = problem.model->affine_jacobian(p, &jac);
  // Every model is affine, so work in the 12 affine coordinates a = (vec M row-major, b):
  // ∂r/∂a = w·[u ⊗ (x+b); Mᵀu] with u = M(x+b)/n. Both halves are linear in
  // z = [(x+b)⊗(x+b) (6 distinct products); x+b] / n, so ∂r/∂a = w·L·z for a 12×9 L fixed
  // per evaluation. Per point that is a 9×9 symmetric update (45 products) whatever the
  // model; then H = Aᵀ L (Σ ρ' w² z zᵀ) Lᵀ A and g = Aᵀ L Σ ρ' w r z, with A = ∂a/∂p.
  using Vec9 = Eigen::Matrix<double, 9, 1>;
  using Mat9 = Eigen::Matrix<double, 9, 9>;
  struct Part {
    double cost = 0, chi2 = 0, irls_ss = 0;
    double Z[45] = {};  // upper triangle of Σ ρ' w² z zᵀ, row by row
    double gamma[9] = {};
  };
  const unsigned nt = std::max(1u, threads);
  std::vector<Part> part(nt);
  const Mat3 M = a.M;
  const Vec3 b = a.b;
  const double t = problem.target;
  const bool plain = robust.loss == RobustLoss::kNone;
  if (plain) {
    const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> Mr = M;
    detail::parallel_chunks(problem.points.size(), nt, [&](unsigned th, std::size_t lo, std::size_t hi) {
      PlainSums ps;
      plain_sums(problem.points.data(), problem.weights.empty() ? nullptr : problem.weights.data(), lo, hi,
                 Mr.data(), b.data(), t, with_derivatives, &ps);
      Part q;
      q.cost = q.chi2 = q.irls_ss = ps.cost;
      int idx = 0;
      for (int r1 = 0; r1 < 9; ++r1) {
        for (int c = r1; c < 9; ++c) q.Z[idx++] = ps.Z[r1 * 9 + c];
        q.gamma[r1] = ps.gamma[r1];
      }
      part[th] = q;
    });
  } else
  detail::parallel_chunks(problem.points.size(), nt, [&](unsigned th, std::size_t lo, std::size_t hi) {
    Part q;
    double z[9];
    for (std::size_t i = lo; i < hi; ++i) {
      const Vec3 xb = problem.points[i] + b;
      const Vec3 y = M * xb;
      const double n = y.norm();
      const double w = weight_of(problem, i);
      const double r = w * (n - t);
      const double sq = r * r;
      const double rw = plain ? 1.0 : robust_weight(robust, sq);
      q.cost += plain ? sq : robust_rho(robust, sq);
      q.chi2 += sq;
      q.irls_ss += rw * sq;
      if (!with_derivatives || !(n > 0)) continue;
      const double f = w / n;
      z[0] = f * xb.x() * xb.x();
      z[1] = f * xb.x() * xb.y();
      z[2] = f * xb.x() * xb.z();
      z[3] = f * xb.y() * xb.y();
      z[4] = f * xb.y() * xb.z();
      z[5] = f * xb.z() * xb.z();
      z[6] = f * xb.x();
      z[7] = f * xb.y();
      z[8] = f * xb.z();
      int idx = 0;
      for (int r1 = 0; r1 < 9; ++r1) {
        const double zr = rw * z[r1];
        for (int c = r1; c < 9; ++c) q.Z[idx++] += zr * z[c];
      }
      const double rr = rw * r;
      for (int k = 0; k < 9; ++k) q.gamma[k] += rr * z[k];
    }
    part[th] = q;
  });
  struct Sum {
    double cost = 0, chi2 = 0, irls_ss = 0;
    Mat9 Z = Mat9::Zero();
    Vec9 gamma = Vec9::Zero();
  } sum;
  for (const Part& q : part) {
    sum.cost += q.cost;
    sum.chi2 += q.chi2;
    sum.irls_ss += q.irls_ss;
    int idx = 0;
    for (int r1 = 0; r1 < 9; ++r1) {
      for (int c = r1; c < 9; ++c) {
        sum.Z(r1, c) += q.Z[idx];
        if (c != r1) sum.Z(c, r1) += q.Z[idx];
        ++idx;
      }
      sum.gamma(r1) += q.gamma[r1];
    }
  }
  Normal out;
  out.cost = sum.cost;
  out.chi2 = sum.chi2;
  out.irls_ss = sum.irls_ss;
  if (with_derivatives) {
    chain_to_params(M, jac, sum.Z, sum.gamma, &out);
  } else {
    out.H = Eigen::MatrixXd::Zero(np, np);
    out.g = Eigen::VectorXd::Zero(np);
  }
  out.finite = std::isfinite(out.cost) && out.g.allFinite() && out.H.allFinite();
  return out;
}

double evaluate_cost(const MagnitudeProblem& problem, const double* p, const RobustSpec& robust,
                     unsigned threads) {
  return evaluate_normal(problem, p, robust, false, threads).cost;
}

std::vector<double> magnitude_residuals(const MagnitudeProblem& problem, const double* p) {
  const Affine a = problem.model->affine(p);
  std::vector<double> r(problem.points.size());
  for (std::size_t i = 0; i < r.size(); ++i) r[i] = a.apply(problem.points[i]).norm() - problem.target;
  return r;
}

RobustSpec resolve_robust(const MagnitudeProblem& problem, const SolverOptions& options,
                          const double* p) {
  RobustSpec spec{options.robust, options.robust_scale};
  if (spec.loss == RobustLoss::kNone) return spec;
  if (spec.scale > 0) return spec;
  if (problem.weights_absolute) {
    spec.scale = 3.0;
    return spec;
  }
  std::vector<double> r = magnitude_residuals(problem, p);
  for (std::size_t i = 0; i < r.size(); ++i) r[i] = std::abs(r[i] * weight_of(problem, i));
  const double mad_sigma = 1.4826 * (r.empty() ? 0.0 : detail::median_inplace(r));
  spec.scale = 3.0 * (mad_sigma > 0 ? mad_sigma : 1e-12);
  return spec;
}

Expected<void> check_problem(const MagnitudeProblem& problem) {
  if (problem.model == nullptr) return make_error(ErrorCode::kInvalidArgument, "no model given");
  const int np = problem.model->num_params();
  if (static_cast<int>(problem.initial.size()) != np) {
    return make_error(ErrorCode::kInvalidArgument, "initial guess has " +
                                                       std::to_string(problem.initial.size()) +
                                                       " values, model " + problem.model->name() +
                                                       " needs " + std::to_string(np));
  }
  if (!problem.weights.empty() && problem.weights.size() != problem.points.size()) {
    return make_error(ErrorCode::kInvalidArgument, "weights and points differ in count");
  }
  if (static_cast<int>(problem.points.size()) <= np) {
    return make_error(ErrorCode::kInsufficientData,
                      problem.model->name() + " has " + std::to_string(np) +
                          " parameters and needs more than that many points, got " +
                          std::to_string(problem.points.size()));
  }
  if (!(problem.target > 0) || !std::isfinite(problem.target)) {
    return make_error(ErrorCode::kInvalidArgument, "target magnitude must be positive");
  }
  for (const Vec3& x : problem.points) {
    if (!x.allFinite()) return make_error(ErrorCode::kInvalidArgument, "a point is not finite");
  }
  return {};
}

Expected<void> finish_summary(const MagnitudeProblem& problem, const SolverOptions& options,
                              const RobustSpec& robust, SolveSummary* s) {
  const int np = problem.model->num_params();
  const Normal nrm = evaluate_normal(problem, s->params.data(), robust, true, options.threads);
  s->final_cost = nrm.cost;
  if (!nrm.finite) {
    s->termination = Termination::kFailed;
    s->message = "non-finite cost or derivatives at the solution";
    return make_error(ErrorCode::kNoConvergence, s->message);
  }
  // Scale columns so that the condition number speaks of geometry, not of units.
  Eigen::VectorXd d = nrm.H.diagonal().cwiseSqrt();
  for (int k = 0; k < np; ++k) d(k) = d(k) > 0 ? 1.0 / d(k) : 0.0;
  const Eigen::MatrixXd Hs = d.asDiagonal() * nrm.H * d.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Hs);
  const double emax = es.eigenvalues().maxCoeff(), emin = es.eigenvalues().minCoeff();
  s->condition = emin > 0 ? emax / emin : INFINITY;
  if (!(emin > 1e-6 * emax) || d.minCoeff() == 0) {
    s->termination = Termination::kRankDeficient;
    // Name the worst-determined direction in parameter terms.
    const Eigen::VectorXd v = es.eigenvectors().col(0);
    const auto names = problem.model->param_names();
    int worst = 0;
    v.cwiseAbs().maxCoeff(&worst);
    // The condition number stays in the summary (JSON); the message says what to do.
    s->message = "rank-deficient: the data cannot determine " + names[worst] + "; add orientations that change it";
    return make_error(ErrorCode::kInsufficientData, problem.model->name() + ": " + s->message, ErrorCause::kRankDeficient);
  }
  const Eigen::MatrixXd Hinv_s = es.eigenvectors() * es.eigenvalues().cwiseInverse().asDiagonal() *
                                 es.eigenvectors().transpose();
  Eigen::MatrixXd cov = d.asDiagonal() * Hinv_s * d.asDiagonal();
  const double dof = static_cast<double>(problem.points.size()) - np;
  double sigma2 = 1.0;
  if (!problem.weights_absolute) {
    // Robust: the weighted sum of squares of the inliers stands for the noise level.
    sigma2 = nrm.irls_ss / std::max(1.0, dof);
  } else {
    // Known noise, but a model that does not explain the data (χ²/dof far above 1, e.g.
    // unmodelled cross-axis terms or correlated noise) must not report optimistic σ.
    const double chi2 = nrm.chi2;
    const double k = std::max(1.0, dof);
    // Wilson–Hilferty 99.9 % quantile of χ²(k).
    const double q999 = k * std::pow(1 - 2 / (9 * k) + 3.09 * std::sqrt(2 / (9 * k)), 3);
    if (chi2 > q999) {
      sigma2 = chi2 / k;
      s->message += "; chi2/dof = " + std::to_string(chi2 / k) +
                    " (the model does not explain the data to its noise level): sigma scaled up";
    }
  }
  cov *= sigma2;
  s->residual_sigma = std::sqrt(sigma2);
  s->covariance = cov;
  s->sigma.resize(np);
  for (int k = 0; k < np; ++k) s->sigma[k] = std::sqrt(std::max(0.0, cov(k, k)));
  s->down_weighted.clear();
  if (robust.loss != RobustLoss::kNone) {
    const std::vector<double> r = magnitude_residuals(problem, s->params.data());
    for (std::size_t i = 0; i < r.size(); ++i) {
      const double wr = r[i] * weight_of(problem, i);
      const double w = robust_weight(robust, wr * wr);
      if (w < 0.999) {
        s->down_weighted.push_back(
            DownWeighted{i, problem.t_us.empty() ? 0 : problem.t_us[i], r[i], w});
      }
    }
    std::sort(s->down_weighted.begin(), s->down_weighted.end(),
              [](const DownWeighted& a, const DownWeighted& b) { return a.weight < b.weight; });
  }
  std::string why;
  if (!problem.model->is_valid(s->params.data(), &why)) {
    s->termination = Termination::kFailed;
    s->message = "solution is not a valid calibration: " + why;
    return make_error(ErrorCode::kNoConvergence, problem.model->name() + ": " + s->message);
  }
  return {};
}

}  // namespace imucal::plugin
