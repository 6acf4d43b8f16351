// One contract over every registered solver with every model, on data they can solve.
#include <gtest/gtest.h>

#include <random>

#include "imucal/imucal.hpp"
#include "simulate.hpp"

namespace imucal {
namespace {

struct Case {
  std::string solver, model;
};

class SolverContract : public ::testing::TestWithParam<Case> {};

// A well-conditioned problem: 26 directions over the sphere, small noise, mag-like scale.
MagnitudeProblem make_problem(const SensorModel& m, std::vector<Vec3>* pts, Affine* truth) {
  truth->M << 1.05, 0.02, -0.01, 0.02, 0.96, 0.03, -0.01, 0.03, 1.02;
  if (m.name() == "diag_k") truth->M = Mat3(truth->M.diagonal().asDiagonal());
  if (m.name() == "misalign") truth->M = Mat3(truth->M.triangularView<Eigen::Upper>());
  truth->b << 0.1, -0.05, 0.2;
  std::mt19937_64 rng(7);
  *pts = sim::simulate_mag_sphere(*truth, 500, 0.5, 1e-4, rng);
  MagnitudeProblem p;
  p.model = &m;
  p.points = *pts;
  p.target = 0.5;
  p.initial = m.from_affine(Affine{Mat3::Identity(), -truth->b * 0.0});
  // The course's LM freezes zero parameters: start every solver from a small non-zero guess.
  for (double& v : p.initial) v = v == 0 ? 0.01 : v;
  return p;
}

TEST_P(SolverContract, SolvesAndReportsEverything) {
  const Registry reg = Registry::with_builtins();
  const Solver& s = **reg.solver(GetParam().solver);
  const SensorModel& m = **reg.model(GetParam().model);
  std::vector<Vec3> pts;
  Affine truth;
  MagnitudeProblem p = make_problem(m, &pts, &truth);
  auto r = s.solve(p, SolverOptions{});
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_TRUE(r->is_usable()) << r->brief();
  EXPECT_EQ(static_cast<int>(r->params.size()), m.num_params());
  EXPECT_EQ(static_cast<int>(r->sigma.size()), m.num_params());
  EXPECT_EQ(r->covariance.rows(), m.num_params());
  ASSERT_FALSE(r->cost_history.empty());
  EXPECT_NEAR(r->cost_history.back(), r->final_cost, 1e-9 * (1 + r->final_cost));
  EXPECT_LE(r->final_cost, r->cost_history.front() * (1 + 1e-12));
  for (std::size_t k = 1; k < r->cost_history.size() && GetParam().solver != "ellipsoid_lsq"; ++k) {
    EXPECT_LE(r->cost_history[k], r->cost_history[k - 1] * (1 + 1e-9)) << "iteration " << k;
  }
  const Affine a = m.affine(r->params.data());
  EXPECT_TRUE((a.M.transpose() * a.M).isApprox(truth.M.transpose() * truth.M, 2e-3)) << a.M;
  EXPECT_LT((a.b - truth.b).norm(), 2e-3);
  for (double sg : r->sigma) EXPECT_TRUE(sg > 0 && std::isfinite(sg));
}

TEST_P(SolverContract, RefusesRankDeficientProblems) {
  const Registry reg = Registry::with_builtins();
  const Solver& s = **reg.solver(GetParam().solver);
  const SensorModel& m = **reg.model(GetParam().model);
  // Every point in the x–y plane: nothing determines z.
  std::vector<Vec3> pts;
  for (int i = 0; i < 200; ++i) {
    const double a = 2 * M_PI * i / 200;
    pts.emplace_back(0.5 * std::cos(a) + 0.1, 0.5 * std::sin(a) - 0.05, 0.2);
  }
  MagnitudeProblem p;
  p.model = &m;
  p.points = pts;
  p.target = 0.5;
  p.initial.assign(static_cast<std::size_t>(m.num_params()), 0.01);
  auto r = s.solve(p, SolverOptions{});
  ASSERT_FALSE(r) << "a rank-deficient fit was returned: " << r->brief();
  EXPECT_EQ(r.error().code, ErrorCode::kInsufficientData) << r.error().message;
}

// calibrate_mag turns a rank-deficient refusal into coverage advice by its cause, not its words.
TEST(SolverRefusal, RankDeficiencyIsMarkedAsItsCause) {
  const Registry reg = Registry::with_builtins();
  const SensorModel& m = **reg.model("ellipsoid");
  std::vector<Vec3> pts;  // every point in the x–y plane, as in RefusesRankDeficientProblems
  for (int i = 0; i < 200; ++i) {
    const double a = 2 * M_PI * i / 200;
    pts.emplace_back(0.5 * std::cos(a) + 0.1, 0.5 * std::sin(a) - 0.05, 0.2);
  }
  MagnitudeProblem p;
  p.model = &m;
  p.points = pts;
  p.target = 0.5;
  p.initial.assign(static_cast<std::size_t>(m.num_params()), 0.01);
  auto r = (*reg.solver("ceres_lm"))->solve(p, SolverOptions{});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kInsufficientData) << r.error().message;
  EXPECT_EQ(r.error().cause, ErrorCause::kRankDeficient) << r.error().message;
}

TEST_P(SolverContract, RefusesTooFewPoints) {
  const Registry reg = Registry::with_builtins();
  const Solver& s = **reg.solver(GetParam().solver);
  const SensorModel& m = **reg.model(GetParam().model);
  std::vector<Vec3> pts(3, Vec3(1, 2, 3));
  MagnitudeProblem p;
  p.model = &m;
  p.points = pts;
  p.initial.assign(static_cast<std::size_t>(m.num_params()), 0.01);
  auto r = s.solve(p, SolverOptions{});
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("needs more than"), std::string::npos) << r.error().message;
}

void PrintTo(const Case& c, std::ostream* os) { *os << c.solver << "/" << c.model; }

std::vector<Case> all_cases() {
  std::vector<Case> v;
  const Registry reg = Registry::with_builtins();
  for (const auto& s : reg.solver_names())
    for (const auto& m : reg.model_names())
      if ((*reg.model(m))->magnitude_model()) v.push_back({s, m});
  return v;
}

INSTANTIATE_TEST_SUITE_P(AllSolversAllModels, SolverContract, ::testing::ValuesIn(all_cases()),
                         [](const auto& info) { return info.param.solver + "_" + info.param.model; });

}  // namespace
}  // namespace imucal
