#include "plugins/solvers/ceres_lm/ceres_lm.hpp"

#include <ceres/ceres.h>

#include <Eigen/Eigenvalues>

#include <memory>

#include "imucal/plugin/weighted_problem.hpp"
#include "imucal/registry.hpp"

namespace imucal {
namespace {

// One cost function over a run of points: large problems then cost a few hundred residual
// blocks instead of a million.
class ChunkCost final : public ceres::CostFunction {
 public:
  ChunkCost(const MagnitudeProblem& problem, std::size_t lo, std::size_t hi)
      : problem_(problem), lo_(lo), hi_(hi) {
    set_num_residuals(static_cast<int>(hi - lo));
    mutable_parameter_block_sizes()->push_back(problem.model->num_params());
  }
  bool Evaluate(double const* const* params, double* residuals, double** jacobians) const override {
    AffineJacobian jac;
    const Affine a = problem_.model->affine_jacobian(params[0], &jac);
    const int np = problem_.model->num_params();
    double* J = (jacobians != nullptr) ? jacobians[0] : nullptr;
    for (std::size_t i = lo_; i < hi_; ++i) {
      const std::size_t j = i - lo_;
      const double w = problem_.weights.empty() ? 1.0 : problem_.weights[i];
      plugin::residual_row(a, jac, problem_.points[i], problem_.target, w, residuals + j,
                           J != nullptr ? J + j * np : nullptr);
    }
    return true;
  }

 private:
  const MagnitudeProblem& problem_;
  std::size_t lo_, hi_;
};

// The whole problem as N+1 residuals that reproduce it exactly for Gauss-Newton and LM:
// with JᵀJ = RᵀR, e = R⁻ᵀJᵀr and a last residual √(Σr² − |e|²) of zero derivative, the
// cost, gradient Rᵀe = Jᵀr and model matrix RᵀR are those of the full problem, while each
// evaluation is one pass over the points (both cores) instead of a dense N×9 Jacobian.
class CompressedCost final : public ceres::CostFunction {
 public:
  CompressedCost(const MagnitudeProblem& problem, unsigned threads) : problem_(problem), threads_(threads) {
    np_ = problem.model->num_params();
    set_num_residuals(np_ + 1);
    mutable_parameter_block_sizes()->push_back(np_);
  }
  bool Evaluate(double const* const* params, double* residuals, double** jacobians) const override {
    const plugin::RobustSpec none;
    const bool want_jac = jacobians != nullptr && jacobians[0] != nullptr;
    if (!want_jac) {
      // Trial points: Ceres uses only the cost ½|residuals|², so one cheap pass suffices.
      const double c = plugin::evaluate_cost(problem_, params[0], none, threads_);
      if (!std::isfinite(c)) return false;
      residuals[0] = std::sqrt(c);
      for (int k = 1; k <= np_; ++k) residuals[k] = 0;
      return true;
    }
    const plugin::Normal n = plugin::evaluate_normal(problem_, params[0], none, true, threads_);
    if (!n.finite) return false;
    // R from the eigen decomposition, so that a singular JᵀJ still gives a valid factor.
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(n.H);
    const Eigen::VectorXd lam = es.eigenvalues().cwiseMax(0.0);
    const double tiny = 1e-300;
    Eigen::MatrixXd R = lam.cwiseSqrt().asDiagonal() * es.eigenvectors().transpose();
    Eigen::VectorXd e(np_);
    const Eigen::VectorXd proj = es.eigenvectors().transpose() * n.g;
    for (int k = 0; k < np_; ++k) e(k) = lam(k) > tiny ? proj(k) / std::sqrt(lam(k)) : 0.0;
    for (int k = 0; k < np_; ++k) residuals[k] = e(k);
    residuals[np_] = std::sqrt(std::max(0.0, n.cost - e.squaredNorm()));
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      double* J = jacobians[0];
      for (int r = 0; r < np_; ++r)
        for (int c = 0; c < np_; ++c) J[r * np_ + c] = R(r, c);
      for (int c = 0; c < np_; ++c) J[np_ * np_ + c] = 0.0;
    }
    return true;
  }

 private:
  const MagnitudeProblem& problem_;
  unsigned threads_;
  int np_ = 0;
};

class CeresLm final : public Solver {
 public:
  std::string name() const override { return "ceres_lm"; }
  std::string description() const override {
    return "Ceres Levenberg-Marquardt (default); --robust huber|cauchy down-weights outliers";
  }

  Expected<SolveSummary> solve(const MagnitudeProblem& problem,
                               const SolverOptions& options) const override {
    if (auto ok = plugin::check_problem(problem); !ok) return ok.error();
    std::string why;
    if (!options.is_valid(&why)) return make_error(ErrorCode::kInvalidArgument, why);
    SolveSummary s;
    s.params = problem.initial;
    const plugin::RobustSpec robust = plugin::resolve_robust(problem, options, s.params.data());

    ceres::Problem::Options popt;
    popt.cost_function_ownership = ceres::TAKE_OWNERSHIP;
    popt.loss_function_ownership = ceres::TAKE_OWNERSHIP;
    ceres::Problem cp(popt);
    const std::size_t n = problem.points.size();
    const bool compressed = robust.loss == RobustLoss::kNone && n > 2000;
    if (compressed) cp.AddResidualBlock(new CompressedCost(problem, std::max(1u, options.threads)), nullptr, s.params.data());
    // A robust loss acts on a whole residual block, so then each point is its own block.
    const std::size_t chunk = robust.loss == RobustLoss::kNone ? 1024 : 1;
    for (std::size_t lo = 0; lo < n && !compressed; lo += chunk) {
      const std::size_t hi = std::min(n, lo + chunk);
      ceres::LossFunction* loss = nullptr;
      if (robust.loss == RobustLoss::kHuber) loss = new ceres::HuberLoss(robust.scale);
      if (robust.loss == RobustLoss::kCauchy) loss = new ceres::CauchyLoss(robust.scale);
      cp.AddResidualBlock(new ChunkCost(problem, lo, hi), loss, s.params.data());
    }
    ceres::Solver::Options co;
    co.minimizer_type = ceres::TRUST_REGION;
    co.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
    co.linear_solver_type = (n > 5000 && !compressed) ? ceres::DENSE_NORMAL_CHOLESKY : ceres::DENSE_QR;
    co.max_num_iterations = options.max_iterations;
    co.function_tolerance = options.function_tolerance;
    co.gradient_tolerance = options.gradient_tolerance;
    co.parameter_tolerance = options.parameter_tolerance;
    co.num_threads = static_cast<int>(std::max(1u, options.threads));
    co.logging_type = ceres::SILENT;
    co.minimizer_progress_to_stdout = false;
    ceres::Solver::Summary cs;
    ceres::Solve(co, &cp, &cs);

    // Ceres reports ½Σρ; imucal's cost is Σρ.
    for (const auto& it : cs.iterations) s.cost_history.push_back(2 * it.cost);
    s.iterations = static_cast<int>(cs.iterations.size()) - 1;
    s.message = cs.message;
    switch (cs.termination_type) {
      case ceres::CONVERGENCE: s.termination = Termination::kConverged; break;
      case ceres::NO_CONVERGENCE: s.termination = Termination::kMaxIterations; break;
      default:
        s.termination = Termination::kFailed;
        return make_error(ErrorCode::kNoConvergence, "ceres_lm failed: " + cs.message);
    }
    if (auto fin = plugin::finish_summary(problem, options, robust, &s); !fin) return plugin::refusal(fin.error(), s);
    return s;
  }
};

}  // namespace

void register_ceres_lm(Registry& registry) { registry.add_solver(std::make_unique<CeresLm>()); }

}  // namespace imucal
