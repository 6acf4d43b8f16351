#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <regex>
#include <Eigen/Geometry>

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

// On two threads the per-direction work is split, the sums not: the figures are the serial
// ones to the bit, and the cell counts are each direction's own cell (counted here one by one).
TEST(Coverage, TwoThreadsGiveTheSerialFigures) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n01;
  std::vector<Vec3> v;
  for (int i = 0; i < 60000; ++i) {
    const Vec3 u = Vec3(n01(rng), n01(rng), n01(rng) * 0.3 + 0.8).normalized();  // a lopsided cover
    v.push_back(u * (0.5 + 0.01 * n01(rng)) + Vec3(0.02, -0.01, 0.0));
  }
  std::array<int, 100> cells{};
  std::array<bool, 80> sections{};
  for (const Vec3& x : v) ++cells[motioncal_cell(x)], sections[geodesic_section(x)] = true;
  const SphereCoverage one = sphere_coverage(v, 1), two = sphere_coverage(v, 2);
  EXPECT_EQ(two.cells, cells);
  EXPECT_EQ(two.geodesic, sections);
  EXPECT_EQ(one.cells, two.cells);
  EXPECT_EQ(one.geodesic, two.geodesic);
  EXPECT_EQ(std::memcmp(&one.variance_pct, &two.variance_pct, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&one.wobble_pct, &two.wobble_pct, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&one.gaps_pct, &two.gaps_pct, sizeof(double)), 0);
  EXPECT_EQ(one.occupied, two.occupied);
  EXPECT_EQ(one.geodesic_hit, two.geodesic_hit);
  EXPECT_GT(one.gaps_pct, 0);  // lopsided: some cells empty, so the figures are not trivial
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

// The advisors never name a pose already held: the live screen refuses a repeat, and "next pose:
// left side down" (or "add a pose left side down") beside a left side already held confused.
TEST(Quality, NextPoseIsNeverOneAlreadyHeld) {
  const Registry reg = Registry::with_builtins();
  QualityContext qc;
  qc.registry = &reg;
  int advised = 0;
  // Poses crowded on the nose-up side with nose down held once: one more nose down would help
  // most, but it is held already.
  const double h = std::sqrt(0.5);
  const std::vector<Vec3> crowded = {Vec3(1, 0, 0), Vec3(h, h, 0), Vec3(h, -h, 0), Vec3(h, 0, h), Vec3(h, 0, -h), Vec3(0, 1, 0),
                                     Vec3(0, -1, 0), Vec3(0, 0, 1), Vec3(0, 0, -1), Vec3(-1, 0, 0)};
  for (std::size_t n : {0, 7, 8, 9}) {
    std::mt19937_64 rng(n);
    std::vector<Vec3> dirs = sim::course_directions();
    dirs.resize(n);
    if (n == 0) dirs = crowded;
    const auto fps = sim::simulate_feature_points(sim::example_truth().accel, dirs, 9.80665, 0.02, 200, rng);
    auto r = calibrate_accel_points(reg, fps, AccelTaskOptions{});
    ASSERT_TRUE(r) << r.error().message;
    std::vector<Vec3> raw;
    for (const FeaturePoint& f : fps) raw.push_back(f.mean);
    std::vector<std::string> held;
    for (const PointReport& p : r->points) held.push_back(describe_direction(p.calibrated));
    for (const std::string& a : assess(*r, raw, qc).advice) {
      // "next pose: WORDS (worst-case ...)" and the misalignment hint's "... add a pose WORDS".
      std::string words;
      if (a.rfind("next pose: ", 0) == 0) words = a.substr(11, a.find(" (worst-case") - 11);
      else if (a.find("add a pose ") != std::string::npos) words = a.substr(a.find("add a pose ") + 11);
      else continue;
      ++advised;
      for (const std::string& w : held) EXPECT_NE(words, w) << n << " poses: " << a;
    }
  }
  EXPECT_GT(advised, 0);
}

TEST(Quality, DescribesPosesInWords) {
  EXPECT_EQ(describe_direction(Vec3(0, 0, -1)), "level");
  EXPECT_EQ(describe_direction(Vec3(-1, -1, 0)), "tilted 45 deg from nose down toward right side down");
}

}  // namespace
}  // namespace imucal

namespace imucal {
namespace {

// The magnetometer hint in words: the heading, pitch and roll it names, turned into an attitude
// (ZYX, body FRD to NED), bring the sensor direction onto the field within the rounding.
TEST(Quality, FieldPoseInWordsPutsTheDirectionOnTheField) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0, 1);
  for (double inc : {0.0, 48.5, 66.0, -60.0}) {
    const Vec3 f(std::cos(inc * M_PI / 180), 0, std::sin(inc * M_PI / 180));
    for (int k = 0; k < 40; ++k) {
      const Vec3 d = Vec3(n(rng), n(rng), n(rng)).normalized();
      const std::string s = describe_field_pose(d, inc);
      std::smatch m;
      ASSERT_TRUE(std::regex_search(s, m, std::regex(R"(heading (\d+), pitch ([+-]\d+), roll ([+-]\d+) deg)"))) << s;
      const double y = std::stod(m[1]) * M_PI / 180, p = std::stod(m[2]) * M_PI / 180, r = std::stod(m[3]) * M_PI / 180;
      const Mat3 R = (Eigen::AngleAxisd(y, Vec3::UnitZ()) * Eigen::AngleAxisd(p, Vec3::UnitY()) * Eigen::AngleAxisd(r, Vec3::UnitX()))
                         .toRotationMatrix();
      EXPECT_LT(std::acos(std::clamp((R * d).dot(f), -1.0, 1.0)) * 180 / M_PI, 2.0) << s;
      // The words agree with the numbers.
      if (std::abs(std::stod(m[2])) >= 5) {
        EXPECT_NE(s.find(std::stod(m[2]) > 0 ? "deg up" : "deg down"), std::string::npos) << s;
      }
      EXPECT_EQ(s.find("sensor direction"), std::string::npos);
    }
  }
}

}  // namespace
}  // namespace imucal
