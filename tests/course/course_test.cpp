// The course's properties: the analysis experiment (g = 1 vs 9.8) and course_lm vs ceres_lm.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "imucal/imucal.hpp"
#include "simulate.hpp"
#include "support/mat_writer.hpp"
#include "support/test_util.hpp"

namespace imucal {
namespace {

// Course-like data: PX4-calibrated-then-undone readings at the ten poses, given as averaged
// feature points without samples (as AccRaw.mat).
std::vector<FeaturePoint> course_points(std::uint64_t seed) {
  Affine truth;
  truth.M = Vec3(0.9912, 0.9974, 0.9947).asDiagonal();
  truth.b << 0.0168, 0.2691, 0.1253;
  std::mt19937_64 rng(seed);
  auto pts = sim::simulate_feature_points(truth, sim::course_directions(), 9.8, 0.02, 400, rng);
  for (auto& p : pts) p.count = 0, p.cov.setZero();  // given points carry no covariance
  return pts;
}

SensorResult fit(const std::vector<FeaturePoint>& pts, double g, const std::string& solver) {
  const Registry reg = Registry::with_builtins();
  AccelTaskOptions o;
  o.gravity_mps2 = g;
  o.solver = solver;
  auto r = calibrate_accel_points(reg, pts, o);
  EXPECT_TRUE(r) << r.error().message;
  return *r;
}

TEST(Course, GravityOneScalesKAndKeepsBAndAngles) {
  const auto pts = course_points(3);
  for (const std::string solver : {"ceres_lm", "course_lm"}) {
    const SensorResult a = fit(pts, 9.8, solver), b = fit(pts, 1.0, solver);
    // Tolerances: ceres converges to 1e-12; the course's LM stops at a relative step of 1e-6.
    const double tol = solver == "ceres_lm" ? 1e-9 : 1e-5;
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(b.calibration.affine.M(i, i) / a.calibration.affine.M(i, i), 1 / 9.8, tol) << solver;
      EXPECT_NEAR(b.calibration.affine.b(i), a.calibration.affine.b(i), tol * 10) << solver;
    }
    ASSERT_EQ(a.points.size(), b.points.size());
    for (std::size_t k = 0; k < a.points.size(); ++k) {
      EXPECT_NEAR(a.points[k].pitch_deg, b.points[k].pitch_deg, 1e-3) << solver;
      EXPECT_NEAR(a.points[k].roll_deg, b.points[k].roll_deg, 1e-3) << solver;
      EXPECT_EQ(a.points[k].point.label, b.points[k].point.label);
    }
  }
}

TEST(Course, CourseLmAgreesWithCeresLm) {
  const auto pts = course_points(11);
  const SensorResult c = fit(pts, 9.8, "ceres_lm"), l = fit(pts, 9.8, "course_lm");
  for (std::size_t k = 0; k < c.calibration.params.size(); ++k) {
    EXPECT_NEAR(c.calibration.params[k], l.calibration.params[k], 1e-5) << c.calibration.param_names[k];
  }
  EXPECT_GT(l.summary.iterations, 2);  // the course's stop tests start after iteration 2
  // The course started from its own p_init, not from the data.
  EXPECT_NE(l.warnings.front().find("p_init"), std::string::npos);
}

TEST(Course, CourseLmFreezesParametersThatStartAtZero) {
  const Registry reg = Registry::with_builtins();
  const SensorModel& m = **reg.model("diag_k");
  const auto pts = course_points(5);
  std::vector<Vec3> x;
  for (const auto& p : pts) x.push_back(p.mean);
  MagnitudeProblem p;
  p.model = &m;
  p.points = x;
  p.target = 9.8;
  p.initial = {0, 0, 0, 0.1, 0.1, 0.0};  // bz starts at 0: the course never moves it
  auto r = (*reg.solver("course_lm"))->solve(p, SolverOptions{});
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->params[5], 0.0);
  EXPECT_NE(r->params[3], 0.1);
  EXPECT_NE(r->message.find("bz frozen"), std::string::npos) << r->message;
}

TEST(Course, BatchOnAccRawMatShowsTheAnalysisExperiment) {
  const auto pts = course_points(21);
  std::vector<double> colmajor;
  for (const auto& p : pts)
    for (int a = 0; a < 3; ++a) colmajor.push_back(p.mean(a));
  const std::string mat = test::tmp_path("AccRaw.mat");
  ASSERT_TRUE(test::write_mat(mat, "AccRaw", 3, pts.size(), colmajor));
  std::string out;
  const std::string j98 = test::tmp_path("acc98.json"), j1 = test::tmp_path("acc1.json");
  ASSERT_EQ(test::run(std::string(IMUCAL_BATCH_EXE) + " --gravity 9.8 --json " + j98 + " " + mat, &out), 0) << out;
  ASSERT_EQ(test::run(std::string(IMUCAL_BATCH_EXE) + " --gravity 1 --json " + j1 + " " + mat, &out), 0) << out;
  const auto a = nlohmann::json::parse(test::read_text(j98)), b = nlohmann::json::parse(test::read_text(j1));
  EXPECT_EQ(a["format"], "mat");
  const auto& ca = a["calibrations"][0];
  const auto& cb = b["calibrations"][0];
  EXPECT_EQ(ca["sensor"], "accel");
  EXPECT_EQ(ca["points"].size(), 10u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(cb["M"][i][i].get<double>() / ca["M"][i][i].get<double>(), 1 / 9.8, 1e-9);
    EXPECT_NEAR(cb["b"][i].get<double>(), ca["b"][i].get<double>(), 1e-8);
  }
  for (std::size_t k = 0; k < 10; ++k) {
    EXPECT_NEAR(ca["points"][k]["pitch_deg"].get<double>(), cb["points"][k]["pitch_deg"].get<double>(), 1e-6);
  }
}

}  // namespace
}  // namespace imucal
