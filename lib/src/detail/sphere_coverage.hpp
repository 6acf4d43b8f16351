#pragma once
// How much of the sphere a set of directions covers, said one way for the sphere fit's refusal
// and for auto's look at a flight's attitude before any fit.

#include <Eigen/Eigenvalues>

#include "imucal/types.hpp"

namespace imucal::detail {

/// A cap: the mean unit direction is longer than this, or the directions' smallest spread
/// (eigenvalue of their covariance) is under kCapMinSpread.
constexpr double kCapMeanLength = 0.6;
constexpr double kCapMinSpread = 0.01;

struct DirectionSpread {
  double mean_length = 1;  ///< |mean of the unit directions|: 1 all one way, 0 balanced
  double min_spread = 0;   ///< smallest eigenvalue of their covariance
  bool is_cap() const { return mean_length > kCapMeanLength || min_spread < kCapMinSpread; }
};

/// Accumulates unit directions.
class SpreadSum {
 public:
  void add(const Vec3& v) {
    const double n = v.norm();
    if (!(n > 0) || !std::isfinite(n)) return;
    const Vec3 u = v / n;
    mean_ += u, S_ += u * u.transpose(), ++n_;
  }
  DirectionSpread spread() const {
    if (n_ == 0) return {};
    const double n = static_cast<double>(n_);
    const Vec3 m = mean_ / n;
    const Mat3 C = S_ / n - m * m.transpose();
    return {m.norm(), Eigen::SelfAdjointEigenSolver<Mat3>(C).eigenvalues().minCoeff()};
  }

 private:
  Vec3 mean_ = Vec3::Zero();
  Mat3 S_ = Mat3::Zero();
  std::size_t n_ = 0;
};

}  // namespace imucal::detail
