#pragma once
// The flight fit's Huber least squares over its points, by reweighted normal equations.
//
// In the raw frame the prediction raw = M⁻¹·(expected − k·u) − b is linear in θ' = (M⁻¹, M⁻¹k, b),
// so for fixed weights every point enters only through 31 weighted moments of (expected, u, 1)
// and raw. Each pass over the points (residuals, Huber weights, moments) is followed by a Ceres
// solve of the 12-parameter problem the moments define, in the model's own parameters (held
// terms stay put); the weights are renewed until the Huber cost settles. The minimum is that of
// Ceres with a HuberLoss on every point's residual (tests/fit/flight_solve_test.cpp), at a cost
// of a few passes instead of a Jacobian per point per iteration.

#include <array>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "fit/flight_mag_data.hpp"

namespace imucal::detail {

constexpr int kFlightParams = 12;  // b(3), s_xx s_yy s_zz s_xy s_xz s_yz, k(3)
using FlightParams = std::array<double, kFlightParams>;
using FlightMask = std::array<bool, kFlightParams>;  // true: free

/// raw predicted by the model at p (gauss).
Vec3 flight_predict_raw(const FlightParams& p, const FlightPoint& f);

struct FlightFit {
  FlightParams p{};
  double cost = 0;                   // mean Huber cost per point (Ceres' convention: ½ρ(|r|²))
  int iterations = 0;                // reweighting passes
  bool converged = false;            // the cost settled before the pass limit
  std::vector<double> cost_history;  // per pass, mean per point, from the start
};

/// A weak Gaussian pull towards `start` (1/σ per parameter): for a fit with every term free on a
/// flight that leaves some unseen, whose minimum otherwise runs off along the unseen directions.
struct FlightPrior {
  FlightParams start{}, inv_sigma{};
};

/// The Huber minimum from `start` (plus the prior's cost, when given); held terms keep start's
/// values.
FlightFit solve_flight_huber(std::span<const FlightPoint> pts, const FlightMask& free, double huber_gauss, const FlightParams& start,
                             const FlightPrior* prior = nullptr);

/// Huber-weighted JᵀJ over the 12 parameters at p (weights from the residuals at p), and the
/// weighted residual sum of squares.
struct FlightInformation {
  Eigen::Matrix<double, kFlightParams, kFlightParams> jtj = Eigen::Matrix<double, kFlightParams, kFlightParams>::Zero();
  double weighted_ss = 0;
};
FlightInformation flight_information(std::span<const FlightPoint> pts, const FlightParams& p, double huber_gauss);

}  // namespace imucal::detail
