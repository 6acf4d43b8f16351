// Recovery on synthetic data with known truth, at several noise levels: estimates lie within
// 3σ of the truth by their own reported σ, and the reported σ is within a factor 2 of the
// empirical spread over seeds.
#include <gtest/gtest.h>

#include "recovery/recovery_common.hpp"

namespace imucal::test {
namespace {

class Recovery : public ::testing::TestWithParam<RecoveryCase> {};

TEST_P(Recovery, WithinReportedUncertainty) {
  const Registry reg = Registry::with_builtins();
  const RecoveryCase& c = GetParam();
  const SensorModel& m = **reg.model(c.model);
  const std::vector<double> truth = m.from_affine(c.truth);
  const int n = m.num_params();
  constexpr int kSeeds = 40;
  std::vector<std::vector<double>> est(n), sig(n);
  int outside = 0, total = 0;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    auto r = run_case(reg, c, static_cast<std::uint64_t>(seed));
    ASSERT_TRUE(r) << "seed " << seed << ": " << r.error().message;
    for (int k = 0; k < n; ++k) {
      const double e = r->calibration.params[k], s = r->calibration.sigma[k];
      est[k].push_back(e);
      sig[k].push_back(s);
      ++total;
      if (std::abs(e - truth[k]) > 3 * s) ++outside;
    }
  }
  // 3σ holds for 99.7 % of Gaussian errors; allow for that, not more.
  EXPECT_LE(outside, std::max(1, total / 100)) << outside << " of " << total << " estimates outside 3 sigma";
  for (int k = 0; k < n; ++k) {
    double mean = 0, mean_sig = 0;
    for (int i = 0; i < kSeeds; ++i) mean += est[k][i] / kSeeds, mean_sig += sig[k][i] / kSeeds;
    double var = 0;
    for (int i = 0; i < kSeeds; ++i) var += std::pow(est[k][i] - mean, 2) / (kSeeds - 1);
    const double ratio = mean_sig / std::sqrt(var);
    EXPECT_GT(ratio, 0.5) << m.param_names()[k];
    EXPECT_LT(ratio, 2.0) << m.param_names()[k];
  }
}

INSTANTIATE_TEST_SUITE_P(Synthetic, Recovery, ::testing::ValuesIn(recovery_cases()),
                         [](const auto& info) {
                           std::string s = info.param.name;
                           for (char& ch : s)
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           return s;
                         });

}  // namespace
}  // namespace imucal::test
