#pragma once
/// @file solver.hpp
/// The solver plugin seam: fit a SensorModel so that calibrated magnitudes equal a target.
///
/// Cost (reported by every solver in this one definition, the course's):
/// \f$ F = \sum_i \rho\big((w_i\,(\lVert M(p)(x_i + b(p))\rVert - t))^2\big) \f$.

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "imucal/expected.hpp"
#include "imucal/export.hpp"
#include "imucal/sensor_model.hpp"

namespace imucal {

/// The problem every solver takes.
struct MagnitudeProblem {
  const SensorModel* model = nullptr;
  std::span<const Vec3> points;         ///< raw readings (feature points or samples)
  /// Weight per point, 1/σ of its magnitude residual; empty = all 1.
  std::span<const double> weights;
  /// True when weights are absolute (σ known from the data): the covariance is (JᵀWJ)⁻¹.
  /// False: the noise level is estimated from the residuals.
  bool weights_absolute = false;
  double target = 1.0;                  ///< wanted calibrated magnitude (target units)
  std::vector<double> initial;          ///< initial native parameters
  std::span<const std::int64_t> t_us;   ///< optional time of each point, for listings
};

enum class RobustLoss { kNone, kHuber, kCauchy };
IMUCAL_EXPORT std::string_view to_string(RobustLoss loss);
IMUCAL_EXPORT Expected<RobustLoss> robust_loss_from_string(std::string_view name);

struct SolverOptions {
  int max_iterations = 200;
  double function_tolerance = 1e-12;   ///< relative cost change that ends the run
  double gradient_tolerance = 1e-12;
  double parameter_tolerance = 1e-10;
  RobustLoss robust = RobustLoss::kNone;
  /// Scale of the robust loss in weighted-residual units; 0 = 3 × the MAD-based σ at the
  /// initial guess (for weights_absolute problems: 3).
  double robust_scale = 0.0;
  unsigned threads = 1;                ///< threads for residual evaluation (large problems)
  IMUCAL_EXPORT bool is_valid(std::string* why) const;
};

enum class Termination { kConverged, kMaxIterations, kClosedForm, kFailed, kRankDeficient };
IMUCAL_EXPORT std::string_view to_string(Termination t);

/// A point the robust loss down-weighted.
struct DownWeighted {
  std::size_t index = 0;
  std::int64_t t_us = 0;
  double residual = 0;  ///< magnitude residual, target units
  double weight = 1;    ///< IRLS weight the loss gave it (1 = full)
};

/// What a solver returns (Ceres Summary shape).
struct SolveSummary {
  std::vector<double> params;          ///< native parameters at the solution
  Eigen::MatrixXd covariance;          ///< of the native parameters
  std::vector<double> sigma;           ///< 1σ of each native parameter
  Termination termination = Termination::kFailed;
  std::string message;                 ///< why it ended, in words
  int iterations = 0;
  std::vector<double> cost_history;    ///< cost F at the start and after each iteration
  double final_cost = 0;
  double residual_sigma = 0;           ///< noise level used for the covariance (weighted units)
  double condition = 0;                ///< condition number of the scaled information matrix
  std::vector<DownWeighted> down_weighted;
  bool is_usable() const {
    return termination == Termination::kConverged || termination == Termination::kClosedForm ||
           termination == Termination::kMaxIterations;
  }
  IMUCAL_EXPORT std::string brief() const;
};

/// A solver plugin.
class IMUCAL_EXPORT Solver {
 public:
  virtual ~Solver();
  virtual std::string name() const = 0;
  virtual std::string description() const = 0;
  /// Fits problem.model. Rank-deficient problems are refused (Error kInsufficientData).
  virtual Expected<SolveSummary> solve(const MagnitudeProblem& problem,
                                       const SolverOptions& options) const = 0;
};

}  // namespace imucal
