#include "detail/weighted_problem.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <thread>

namespace imucal::detail {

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

template <class Fn>
void parallel_chunks(std::size_t n, unsigned threads, Fn&& fn) {
  // Small problems are not worth a thread.
  if (threads <= 1 || n < 20000) {
    fn(0, std::size_t{0}, n);
    return;
  }
  std::vector<std::thread> pool;
  const std::size_t per = (n + threads - 1) / threads;
  for (unsigned t = 0; t < threads; ++t) {
    const std::size_t lo = t * per, hi = std::min(n, lo + per);
    if (lo >= hi) break;
    pool.emplace_back([&fn, t, lo, hi] { fn(t, lo, hi); });
  }
  for (auto& th : pool) th.join();
}

}  // namespace

Normal evaluate_normal(const MagnitudeProblem& problem, const double* p, const RobustSpec& robust,
                       bool with_derivatives, unsigned threads) {
  const int np = problem.model->num_params();
  AffineJacobian jac;
  const Affine a = problem.model->affine_jacobian(p, &jac);
  const unsigned nt = std::max(1u, threads);
  std::vector<Normal> part(nt);
  for (auto& q : part) {
    q.g = Eigen::VectorXd::Zero(np);
    q.H = Eigen::MatrixXd::Zero(np, np);
  }
  parallel_chunks(problem.points.size(), nt, [&](unsigned t, std::size_t lo, std::size_t hi) {
    Normal& q = part[t];
    Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 16, 1> row(np);
    double r = 0;
    for (std::size_t i = lo; i < hi; ++i) {
      residual_row(a, jac, problem.points[i], problem.target, weight_of(problem, i), &r,
                   with_derivatives ? row.data() : nullptr);
      const double s = r * r;
      q.cost += robust_rho(robust, s);
      if (with_derivatives) {
        const double rw = robust_weight(robust, s);
        q.g.noalias() += (rw * r) * row;
        q.H.selfadjointView<Eigen::Lower>().rankUpdate(row, rw);
      }
    }
  });
  Normal out = std::move(part[0]);
  for (unsigned t = 1; t < nt; ++t) {
    out.cost += part[t].cost;
    out.g += part[t].g;
    out.H += part[t].H;
  }
  out.H = out.H.selfadjointView<Eigen::Lower>();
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
  auto mid = r.begin() + static_cast<std::ptrdiff_t>(r.size() / 2);
  std::nth_element(r.begin(), mid, r.end());
  const double mad_sigma = 1.4826 * (r.empty() ? 0.0 : *mid);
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
    s->message = "rank-deficient: the data cannot determine " + names[worst] +
                 " (condition " + (std::isfinite(s->condition) ? std::to_string(s->condition) : "inf") +
                 "); add orientations that change it";
    return make_error(ErrorCode::kInsufficientData, problem.model->name() + ": " + s->message);
  }
  const Eigen::MatrixXd Hinv_s = es.eigenvectors() * es.eigenvalues().cwiseInverse().asDiagonal() *
                                 es.eigenvectors().transpose();
  Eigen::MatrixXd cov = d.asDiagonal() * Hinv_s * d.asDiagonal();
  const double dof = static_cast<double>(problem.points.size()) - np;
  double sigma2 = 1.0;
  if (!problem.weights_absolute) {
    // Robust: the weighted sum of squares of the inliers stands for the noise level.
    double ss = 0;
    const std::vector<double> r = magnitude_residuals(problem, s->params.data());
    for (std::size_t i = 0; i < r.size(); ++i) {
      const double wr = r[i] * weight_of(problem, i);
      ss += robust_weight(robust, wr * wr) * wr * wr;
    }
    sigma2 = ss / std::max(1.0, dof);
  }
  if (problem.weights_absolute) {
    // Known noise, but a model that does not explain the data (χ²/dof far above 1, e.g.
    // unmodelled cross-axis terms or correlated noise) must not report optimistic σ.
    const std::vector<double> r = magnitude_residuals(problem, s->params.data());
    double chi2 = 0;
    for (std::size_t i = 0; i < r.size(); ++i) chi2 += std::pow(r[i] * weight_of(problem, i), 2);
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

}  // namespace imucal::detail
