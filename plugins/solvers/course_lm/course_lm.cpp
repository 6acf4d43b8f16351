#include "plugins/solvers/course_lm/course_lm.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <memory>

#include "imucal/plugin/weighted_problem.hpp"
#include "imucal/registry.hpp"

namespace imucal {
namespace {

constexpr double kDp = 0.001;
constexpr double kEps1 = 1e-6;  // gradient
constexpr double kEps2 = 1e-6;  // relative step
constexpr double kEps4 = 1e-6;  // step acceptance
constexpr double kLambda0 = 1e-5;

// The course's step: (JᵀJ + λ diag(JᵀJ)) h = Jᵀr over the free parameters; frozen ones stay.
Eigen::VectorXd damped_step(const Eigen::MatrixXd& JtJ, const Eigen::VectorXd& Jtr, double lambda, const std::vector<int>& free) {
  const int nf = static_cast<int>(free.size());
  Eigen::MatrixXd A(nf, nf);
  Eigen::VectorXd rhs(nf);
  for (int a = 0; a < nf; ++a) {
    rhs(a) = Jtr(free[a]);
    for (int c = 0; c < nf; ++c) A(a, c) = JtJ(free[a], free[c]);
    A(a, a) += lambda * JtJ(free[a], free[a]);
  }
  const Eigen::VectorXd hf = A.ldlt().solve(rhs);
  Eigen::VectorXd h = Eigen::VectorXd::Zero(JtJ.rows());
  for (int a = 0; a < nf; ++a) h(free[a]) = hf(a);
  return h;
}

class CourseLm final : public Solver {
 public:
  std::string name() const override { return "course_lm"; }
  std::string description() const override {
    return "the course's lm.m (relative central differences, Nielsen damping), for course users";
  }

  Expected<SolveSummary> solve(const MagnitudeProblem& problem,
                               const SolverOptions& options) const override {
    if (auto ok = plugin::check_problem(problem); !ok) return ok.error();
    const SensorModel& model = *problem.model;
    const int np = model.num_params();
    const std::size_t m = problem.points.size();
    const std::vector<double> offset = model.course_offset();
    Eigen::VectorXd q(np), q_min(np), q_max(np);
    for (int k = 0; k < np; ++k) {
      q(k) = problem.initial[k] + offset[k];
      q_min(k) = -100 * std::abs(q(k));
      q_max(k) = 100 * std::abs(q(k));
    }
    // Weighted residuals r = w (t − |h(q, x)|), the course's y_dat − y_hat.
    auto residuals = [&](const Eigen::VectorXd& qq) {
      std::vector<double> p(np);
      for (int k = 0; k < np; ++k) p[k] = qq(k) - offset[k];
      const Affine a = model.affine(p.data());
      Eigen::VectorXd r(static_cast<Eigen::Index>(m));
      for (std::size_t i = 0; i < m; ++i) {
        const double w = problem.weights.empty() ? 1.0 : problem.weights[i];
        r(static_cast<Eigen::Index>(i)) = w * (problem.target - a.apply(problem.points[i]).norm());
      }
      return r;
    };
    // J = ∂ŷ/∂q = −∂r/∂q, central differences relative to q_j; zero q_j → zero column.
    auto jacobian = [&](const Eigen::VectorXd& qq) {
      Eigen::MatrixXd J = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(m), np);
      for (int j = 0; j < np; ++j) {
        const double del = kDp * qq(j);
        if (del == 0) continue;
        Eigen::VectorXd qp = qq, qm = qq;
        qp(j) += del;
        qm(j) -= del;
        J.col(j) = -(residuals(qp) - residuals(qm)) / (2 * del);
      }
      return J;
    };
    std::vector<int> free;
    for (int j = 0; j < np; ++j)
      if (q(j) != 0) free.push_back(j);
    const int nf = static_cast<int>(free.size());
    if (nf == 0) return make_error(ErrorCode::kInvalidArgument, "course_lm: every parameter starts at 0 (all frozen)");

    SolveSummary s;
    Eigen::VectorXd r = residuals(q);
    double X2 = r.squaredNorm();
    Eigen::MatrixXd J = jacobian(q);
    Eigen::MatrixXd JtJ = J.transpose() * J;
    Eigen::VectorXd Jtr = J.transpose() * r;
    s.cost_history.push_back(X2);
    double lambda = kLambda0 * JtJ.diagonal().maxCoeff();
    double nu = 2;
    const long max_iter = 200000L * np;
    bool done = Jtr.cwiseAbs().maxCoeff() < kEps1;
    if (done) s.message = "gradient below 1e-6 at the initial guess";
    long it = 0;
    while (!done && it < max_iter) {
      ++it;
      const Eigen::VectorXd h = damped_step(JtJ, Jtr, lambda, free);
      const Eigen::VectorXd q_try = (q + h).cwiseMax(q_min).cwiseMin(q_max);
      const Eigen::VectorXd r_try = residuals(q_try);
      const double X2_try = r_try.squaredNorm();
      const double denom = h.dot(lambda * h + Jtr);
      const double rho = (X2 - X2_try) / denom;
      if (std::isfinite(rho) && rho > kEps4) {
        q = q_try;
        r = r_try;
        X2 = X2_try;
        J = jacobian(q);
        JtJ = J.transpose() * J;
        Jtr = J.transpose() * r;
        lambda *= std::max(1.0 / 3.0, 1 - std::pow(2 * rho - 1, 3));
        nu = 2;
      } else {
        lambda *= nu;
        nu *= 2;
      }
      s.cost_history.push_back(X2);
      if (it > 2) {
        double step = 0;
        for (int a = 0; a < nf; ++a) step = std::max(step, std::abs(h(free[a]) / q(free[a])));
        if (step < kEps2) {
          done = true;
          s.message = "relative step below 1e-6";
        } else if (Jtr.cwiseAbs().maxCoeff() < kEps1) {
          done = true;
          s.message = "gradient below 1e-6";
        }
      }
      if (!std::isfinite(lambda) || !std::isfinite(X2)) break;
    }
    s.iterations = static_cast<int>(it);
    if (done) {
      s.termination = Termination::kConverged;
    } else if (it >= max_iter) {
      s.termination = Termination::kMaxIterations;
      s.message = "iteration cap 200000*N reached";
    } else {
      s.termination = Termination::kFailed;
      return make_error(ErrorCode::kNoConvergence, "course_lm: damping diverged");
    }
    s.params.resize(np);
    for (int k = 0; k < np; ++k) s.params[k] = q(k) - offset[k];
    plugin::RobustSpec none;
    if (auto fin = plugin::finish_summary(problem, options, none, &s); !fin) return fin.error();
    for (int k = 0; k < np; ++k) {
      if (std::find(free.begin(), free.end(), k) == free.end()) {
        s.message += "; " + model.param_names()[k] + " frozen at its initial 0 (course behaviour)";
      }
    }
    return s;
  }
};

}  // namespace

void register_course_lm(Registry& registry) { registry.add_solver(std::make_unique<CourseLm>()); }

}  // namespace imucal
