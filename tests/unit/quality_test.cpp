#include <gtest/gtest.h>

#include <random>

#include "imucal/imucal.hpp"
#include "simulate.hpp"

namespace imucal {
namespace {

TEST(Coverage, EqualAreaCellsAndGeodesicSections) {
  const auto d = sim::sphere_directions(100000);
  std::array<int, 100> n{};
  std::array<int, 80> g{};
  for (const Vec3& u : d) ++n[motioncal_cell(u)], ++g[geodesic_section(u)];
  // Equal area: every cell holds 1000 of 100000 uniform directions, within a few %.
  for (int k = 0; k < 100; ++k) EXPECT_NEAR(n[k], 1000, 60) << "cell " << k;
  for (int k = 0; k < 80; ++k) EXPECT_GT(g[k], 800) << "section " << k;  // 1250 each for equal areas
  std::vector<Vec3> all(d.begin(), d.end());
  const SphereCoverage c = sphere_coverage(all);
  EXPECT_EQ(c.occupied, 100);
  EXPECT_DOUBLE_EQ(c.gaps_pct, 0);
  EXPECT_EQ(c.geodesic_hit, 80);
  EXPECT_LT(c.wobble_pct, 0.5);
  EXPECT_LT(c.variance_pct, 1e-9);
}

TEST(Coverage, AHemisphereLeavesHalfTheCellsEmpty) {
  std::vector<Vec3> half;
  for (const Vec3& u : sim::sphere_directions(20000))
    if (u.z() > 0.01) half.push_back(0.5 * u);
  const SphereCoverage c = sphere_coverage(half);
  EXPECT_NEAR(c.gaps_pct, 50, 1);
  EXPECT_NEAR(c.geodesic_hit, 40, 8);
}

TEST(Quality, UnitsErrorIsFlaggedAgainstTheWmm) {
  // A magnetometer logged in mG and read as gauss: radius 480 "gauss" against a 0.48 G field.
  const Registry reg = Registry::with_builtins();
  std::mt19937_64 rng(2);
  Affine t;
  t.M = Mat3::Identity() / 1000.0;
  t.b = Vec3(-50, 20, 10);
  auto v = sim::simulate_mag_sphere(t, 2000, 0.48, 0.0005, rng);
  MagTaskOptions o;
  o.field_gauss = 0.48;
  auto r = calibrate_mag_vectors(reg, v, o);
  ASSERT_TRUE(r) << r.error().message;
  QualityContext qc;
  qc.registry = &reg;
  qc.field = ExpectedField{};
  qc.field->F_nT = 48000;
  qc.field->I_deg = 60;
  const Quality q = assess(*r, v, qc);
  bool flagged = false, px4_radius_fail = false;
  for (const auto& a : q.advice) flagged = flagged || a.find("wrong units") != std::string::npos;
  for (const auto& c : q.checks) px4_radius_fail = px4_radius_fail || (c.who == "px4" && c.name == "radius" && !c.pass);
  EXPECT_TRUE(flagged);
  EXPECT_TRUE(px4_radius_fail);
  EXPECT_NE(q.verdict.find("PX4 would fail: radius 480"), std::string::npos) << q.verdict;
}

TEST(Quality, TiltAndHeadingErrorsShrinkWithMoreData) {
  const Registry reg = Registry::with_builtins();
  std::mt19937_64 rng(3);
  const Affine t = sim::example_truth().mag;
  QualityContext qc;
  qc.registry = &reg;
  double prev = 1e9;
  for (std::size_t n : {500, 5000, 50000}) {
    const auto v = sim::simulate_mag_sphere(t, n, 0.5, 0.003, rng);
    MagTaskOptions o;
    o.field_gauss = 0.5;
    auto r = calibrate_mag_vectors(reg, v, o);
    ASSERT_TRUE(r);
    const double h = assess(*r, v, qc).heading_error_deg;
    EXPECT_LT(h, prev);
    EXPECT_GT(h, 0);
    prev = h;
  }
}

TEST(Quality, DescribesPosesInWords) {
  EXPECT_EQ(describe_direction(Vec3(0, 0, -1)), "level");
  EXPECT_EQ(describe_direction(Vec3(-1, -1, 0)), "tilted 45 deg from nose down toward right side down");
}

}  // namespace
}  // namespace imucal
