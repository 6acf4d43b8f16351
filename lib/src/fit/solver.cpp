#include "imucal/solver.hpp"

#include <fmt/format.h>

namespace imucal {

Solver::~Solver() = default;

std::string_view to_string(RobustLoss loss) {
  switch (loss) {
    case RobustLoss::kNone: return "none";
    case RobustLoss::kHuber: return "huber";
    case RobustLoss::kCauchy: return "cauchy";
  }
  return "none";
}

Expected<RobustLoss> robust_loss_from_string(std::string_view name) {
  if (name == "none" || name.empty()) return RobustLoss::kNone;
  if (name == "huber") return RobustLoss::kHuber;
  if (name == "cauchy") return RobustLoss::kCauchy;
  return make_error(ErrorCode::kNotFound,
                    "unknown robust loss '" + std::string(name) + "' (known: none, huber, cauchy)");
}

std::string_view to_string(Termination t) {
  switch (t) {
    case Termination::kConverged: return "converged";
    case Termination::kMaxIterations: return "max_iterations";
    case Termination::kClosedForm: return "closed_form";
    case Termination::kFailed: return "failed";
    case Termination::kRankDeficient: return "rank_deficient";
  }
  return "failed";
}

bool SolverOptions::is_valid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (max_iterations < 1) return fail("max_iterations must be at least 1");
  if (function_tolerance < 0 || gradient_tolerance < 0 || parameter_tolerance < 0)
    return fail("tolerances must not be negative");
  if (robust_scale < 0) return fail("robust_scale must not be negative");
  return true;
}

std::string SolveSummary::brief() const {
  return fmt::format("{} after {} iterations, cost {:.6g} → {:.6g} ({})", to_string(termination), iterations,
                     cost_history.empty() ? final_cost : cost_history.front(), final_cost, message);
}

}  // namespace imucal
