#pragma once
/// @file ceres_lm.hpp
/// Solver `ceres_lm`: Ceres Levenberg–Marquardt on the weighted magnitude residuals, with an
/// optional Huber or Cauchy loss (the default solver).
namespace imucal {
class Registry;
void register_ceres_lm(Registry& registry);
}  // namespace imucal
