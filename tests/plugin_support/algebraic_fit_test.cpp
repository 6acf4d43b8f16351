#include <gtest/gtest.h>

#include <random>

#include "imucal/plugin/algebraic_fit.hpp"
#include "simulate.hpp"

namespace imucal::plugin {
namespace {

TEST(AlgebraicFit, RecoversAnEllipsoidExactlyWithoutNoise) {
  Affine t;
  t.M << 1.1, 0.05, -0.02, 0.05, 0.9, 0.03, -0.02, 0.03, 1.05;
  t.b << 0.2, -0.1, 0.05;
  std::mt19937_64 rng(1);
  const auto pts = sim::simulate_mag_sphere(t, 200, 0.5, 0.0, rng);
  auto a = fit_quadric(pts, QuadricFamily::kGeneral, 0.5);
  ASSERT_TRUE(a) << a.error().message;
  EXPECT_TRUE(a->M.isApprox(t.M, 1e-9)) << a->M;
  EXPECT_TRUE(a->b.isApprox(t.b, 1e-9));
}

TEST(AlgebraicFit, WorksInRawCounts) {
  Affine t;
  t.M = Vec3(1 / 414.0, 1 / 410.0, 1 / 418.0).asDiagonal();
  t.b << -33000, -33300, -32800;
  std::mt19937_64 rng(2);
  const auto pts = sim::simulate_mag_sphere(t, 100, 9.8, 0.0, rng);
  auto a = fit_quadric(pts, QuadricFamily::kAxisAligned, 9.8);
  ASSERT_TRUE(a) << a.error().message;
  EXPECT_TRUE(a->M.isApprox(t.M, 1e-7));
  EXPECT_TRUE(a->b.isApprox(t.b, 1e-9));
}

TEST(AlgebraicFit, RefusesDegenerateInput) {
  std::vector<Vec3> same(20, Vec3(1, 2, 3));
  EXPECT_FALSE(fit_quadric(same, QuadricFamily::kSphere, 1));
  std::vector<Vec3> few(3, Vec3(1, 2, 3));
  EXPECT_FALSE(fit_quadric(few, QuadricFamily::kGeneral, 1));
}

}  // namespace
}  // namespace imucal::plugin
