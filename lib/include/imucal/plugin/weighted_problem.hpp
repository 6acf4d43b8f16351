#pragma once
// Shared numerics of every solver: residuals, normal equations, robust weights, covariance
// and the rank check, so that all solvers report the same quantities the same way.

#include <Eigen/Core>
#include <vector>

#include "imucal/expected.hpp"
#include "imucal/export.hpp"
#include "imucal/solver.hpp"

namespace imucal::plugin {

/// The robust loss actually used (scale resolved).
struct RobustSpec {
  RobustLoss loss = RobustLoss::kNone;
  double scale = 1.0;  ///< in weighted-residual units
};
/// rho(s) with s = squared weighted residual (rho(s) = s without a loss).
IMUCAL_EXPORT double robust_rho(const RobustSpec& spec, double s);
/// rho'(s): the IRLS weight of a point.
IMUCAL_EXPORT double robust_weight(const RobustSpec& spec, double s);
/// Resolves options.robust_scale = 0 into a scale from the residuals at p.
IMUCAL_EXPORT RobustSpec resolve_robust(const MagnitudeProblem& problem, const SolverOptions& options,
                          const double* p);

/// Cost F (the documented definition), gradient g = Σ ρ' w² r ∂r/∂p and Gauss-Newton
/// matrix H = Σ ρ' w² ∂r/∂pᵀ ∂r/∂p at p.
struct Normal {
  double cost = 0;
  double chi2 = 0;         ///< Σ (w r)², without the loss
  double irls_ss = 0;      ///< Σ ρ'·(w r)², the inliers' weighted sum of squares
  Eigen::VectorXd g;
  Eigen::MatrixXd H;
  bool finite = true;
};
IMUCAL_EXPORT Normal evaluate_normal(const MagnitudeProblem& problem, const double* p, const RobustSpec& robust,
                       bool with_derivatives, unsigned threads);

/// Only the cost F at p.
IMUCAL_EXPORT double evaluate_cost(const MagnitudeProblem& problem, const double* p, const RobustSpec& robust,
                     unsigned threads);

/// Unweighted magnitude residuals |M(x+b)| − target of every point.
IMUCAL_EXPORT std::vector<double> magnitude_residuals(const MagnitudeProblem& problem, const double* p);

/// Weighted residual r_i·w_i and Jacobian row of point i (N values) at p, given the affine
/// form and its derivatives at p.
IMUCAL_EXPORT void residual_row(const Affine& a, const AffineJacobian& jac, const Vec3& x, double target,
                  double w, double* r, double* row);

/// Fills covariance, sigma, residual_sigma, condition and down_weighted of `s` at s->params.
/// Errors (kInsufficientData) when the information matrix is rank-deficient.
IMUCAL_EXPORT Expected<void> finish_summary(const MagnitudeProblem& problem, const SolverOptions& options,
                              const RobustSpec& robust, SolveSummary* s);

/// The refusal of finish_summary with its cause: kRankDeficient when it ended `s` so
/// (s.termination), which calibrate_mag turns into advice on coverage.
inline Error refusal(Error e, const SolveSummary& s) {
  if (s.termination == Termination::kRankDeficient) e.cause = ErrorCause::kRankDeficient;
  return e;
}

/// Problems checked the same way for every solver.
IMUCAL_EXPORT Expected<void> check_problem(const MagnitudeProblem& problem);

}  // namespace imucal::plugin
