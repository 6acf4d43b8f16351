// Efficiency: over 200 fixed seeds of white-noise data, the empirical spread of every
// parameter is within 20 % of its Cramér–Rao bound (computed from the truth and the noise).
#include <gtest/gtest.h>

#include <cstdio>

#include "recovery/recovery_common.hpp"

namespace imucal::test {
namespace {

void check_efficiency(const RecoveryCase& c) {
  const Registry reg = Registry::with_builtins();
  const SensorModel& m = **reg.model(c.model);
  const Eigen::MatrixXd crb = cramer_rao(m, c);
  const int n = m.num_params();
  constexpr int kSeeds = 200;
  std::vector<std::vector<double>> est(n);
  for (int seed = 1000; seed < 1000 + kSeeds; ++seed) {
    auto r = run_case(reg, c, static_cast<std::uint64_t>(seed));
    ASSERT_TRUE(r) << r.error().message;
    for (int k = 0; k < n; ++k) est[k].push_back(r->calibration.params[k]);
  }
  for (int k = 0; k < n; ++k) {
    double mean = 0;
    for (double e : est[k]) mean += e / kSeeds;
    double var = 0;
    for (double e : est[k]) var += (e - mean) * (e - mean) / (kSeeds - 1);
    const double ratio = std::sqrt(var) / std::sqrt(crb(k, k));
    std::printf("  %-10s %-4s empirical sd %.4g  CRB sd %.4g  ratio %.3f\n", c.model.c_str(),
                m.param_names()[k].c_str(), std::sqrt(var), std::sqrt(crb(k, k)), ratio);
    EXPECT_GT(ratio, 0.8) << m.param_names()[k];
    EXPECT_LT(ratio, 1.2) << m.param_names()[k];
  }
}

TEST(Efficiency, AccelerometerCoursePosesNearCramerRao) {
  const sim::Truth t = sim::example_truth();
  check_efficiency({"accel", SensorKind::kAccel, "diag_k", canonical("diag_k", t.accel), sim::course_directions(), 200,
                    0.02, 9.80665});
}

TEST(Efficiency, AccelerometerMisalignNearCramerRao) {
  const sim::Truth t = sim::example_truth();
  check_efficiency({"accel", SensorKind::kAccel, "misalign", canonical("misalign", t.accel), sim::sphere_directions(24),
                    200, 0.02, 9.80665});
}

TEST(Efficiency, MagnetometerEllipsoidNearCramerRao) {
  const sim::Truth t = sim::example_truth();
  check_efficiency({"mag", SensorKind::kMag, "ellipsoid", canonical("ellipsoid", t.mag), {}, 2000, 0.003, 0.5});
}

}  // namespace
}  // namespace imucal::test
