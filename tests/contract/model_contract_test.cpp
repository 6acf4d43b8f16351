// One contract over every registered model: zero is identity, apply/invert round trip,
// autodiff Jacobian against central differences, from_affine preserves magnitudes.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "imucal/imucal.hpp"

namespace imucal {
namespace {

class ModelContract : public ::testing::TestWithParam<std::string> {
 protected:
  Registry reg_ = Registry::with_builtins();
  const SensorModel& model() { return **reg_.model(GetParam()); }
};

TEST_P(ModelContract, ZeroIsIdentity) {
  const SensorModel& m = model();
  const std::vector<double> zero(static_cast<std::size_t>(m.num_params()), 0.0);
  const Affine a = m.affine(zero.data());
  EXPECT_TRUE(a.M.isApprox(Mat3::Identity(), 0));
  EXPECT_TRUE(a.b.isZero(0));
  EXPECT_EQ(static_cast<int>(m.param_names().size()), m.num_params());
  EXPECT_EQ(static_cast<int>(m.course_offset().size()), m.num_params());
}

TEST_P(ModelContract, ApplyInvertRoundTrip) {
  const SensorModel& m = model();
  for (const auto& p : m.test_instances()) {
    ASSERT_EQ(static_cast<int>(p.size()), m.num_params());
    std::string why;
    EXPECT_TRUE(m.is_valid(p.data(), &why)) << why;
    const Affine a = m.affine(p.data());
    for (const Vec3& raw : {Vec3(1, 2, 3), Vec3(-0.3, 0.2, 9.8), Vec3(33000, 33500, 36000)}) {
      const Vec3 c = m.apply(p.data(), raw);
      EXPECT_NEAR((a.invert(c) - raw).norm() / (1 + raw.norm()), 0, 1e-9);
      EXPECT_NEAR((c - a.M * (raw + a.b)).norm(), 0, 1e-9 * (1 + c.norm()));
    }
  }
}

TEST_P(ModelContract, JacobianMatchesCentralDifferences) {
  const SensorModel& m = model();
  const int n = m.num_params();
  for (const auto& p : m.test_instances()) {
    // A raw point near what the instance calibrates (counts for the counts instance).
    const Affine a = m.affine(p.data());
    const Vec3 raw = a.invert(Vec3(3.0, -4.0, 8.0));
    std::vector<double> J(static_cast<std::size_t>(3 * n));
    m.apply(p.data(), raw, J.data());
    for (int k = 0; k < n; ++k) {
      const double h = 1e-6 * std::max(1.0, std::abs(p[k]));
      std::vector<double> pp = p, pm = p;
      pp[k] += h;
      pm[k] -= h;
      const Vec3 d = (m.apply(pp.data(), raw) - m.apply(pm.data(), raw)) / (2 * h);
      for (int r = 0; r < 3; ++r) {
        EXPECT_NEAR(J[r * n + k], d(r), 1e-5 * (1 + std::abs(d(r)))) << m.name() << " param " << k << " row " << r;
      }
    }
  }
}

TEST_P(ModelContract, FromAffinePreservesMagnitudes) {
  const SensorModel& m = model();
  for (const auto& p : m.test_instances()) {
    const Affine a = m.affine(p.data());
    const std::vector<double> q = m.from_affine(a);
    const Affine b = m.affine(q.data());
    EXPECT_TRUE((a.M.transpose() * a.M).isApprox(b.M.transpose() * b.M, 1e-9)) << m.name();
    EXPECT_TRUE(a.b.isApprox(b.b, 1e-12) || (a.b - b.b).norm() < 1e-12);
  }
  // A rotated version of the same calibration maps to the same magnitudes (what a
  // magnitude cost can see), except for diag_k, which keeps only per-axis lengths.
  if (m.name() != "diag_k") {
    Affine a;
    a.M << 1.05, 0.02, 0.0, 0.0, 0.97, 0.01, 0.0, 0.0, 1.01;
    a.M = Eigen::AngleAxisd(0.3, Vec3(1, 2, 3).normalized()).toRotationMatrix() * a.M;
    a.b << 0.1, -0.2, 0.3;
    const std::vector<double> q = m.from_affine(a);
    const Affine b = m.affine(q.data());
    EXPECT_TRUE((a.M.transpose() * a.M).isApprox(b.M.transpose() * b.M, 1e-9));
  }
}

TEST_P(ModelContract, InvalidParamsAreRefused) {
  const SensorModel& m = model();
  std::vector<double> p(static_cast<std::size_t>(m.num_params()), 0.0);
  p[0] = std::nan("");
  std::string why;
  EXPECT_FALSE(m.is_valid(p.data(), &why));
  EXPECT_NE(why.find("not finite"), std::string::npos);
}

INSTANTIATE_TEST_SUITE_P(AllModels, ModelContract,
                         ::testing::ValuesIn(Registry::with_builtins().model_names()));

TEST(Registry, UnknownNamesListTheKnownOnes) {
  const Registry r = Registry::with_builtins();
  auto m = r.model("nope");
  ASSERT_FALSE(m);
  EXPECT_NE(m.error().message.find("diag_k, misalign, ellipsoid"), std::string::npos);
  auto s = r.solver("nope");
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("ceres_lm"), std::string::npos);
}

}  // namespace
}  // namespace imucal
