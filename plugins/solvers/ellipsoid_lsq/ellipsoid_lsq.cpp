#include "plugins/solvers/ellipsoid_lsq/ellipsoid_lsq.hpp"

#include <memory>

#include "imucal/plugin/algebraic_fit.hpp"
#include "imucal/plugin/weighted_problem.hpp"
#include "imucal/registry.hpp"

namespace imucal {
namespace {

class EllipsoidLsq final : public Solver {
 public:
  std::string name() const override { return "ellipsoid_lsq"; }
  std::string description() const override {
    return "closed-form algebraic ellipsoid fit (no iteration)";
  }
  Expected<SolveSummary> solve(const MagnitudeProblem& problem,
                               const SolverOptions& options) const override {
    if (auto ok = plugin::check_problem(problem); !ok) return ok.error();
    const auto family = problem.model->num_params() <= 6 ? plugin::QuadricFamily::kAxisAligned
                                                         : plugin::QuadricFamily::kGeneral;
    auto fit = plugin::fit_quadric(problem.points, family, problem.target, options.threads);
    if (!fit) return make_error(fit.error().code, "ellipsoid_lsq: " + fit.error().message);
    SolveSummary s;
    s.params = problem.model->from_affine(*fit);
    s.termination = Termination::kClosedForm;
    s.message = "closed-form algebraic fit";
    s.iterations = 0;
    plugin::RobustSpec none;
    if (auto fin = plugin::finish_summary(problem, options, none, &s); !fin) return plugin::refusal(fin.error(), s);
    s.cost_history = {s.final_cost};
    return s;
  }
};

}  // namespace

void register_ellipsoid_lsq(Registry& registry) {
  registry.add_solver(std::make_unique<EllipsoidLsq>());
}

}  // namespace imucal
