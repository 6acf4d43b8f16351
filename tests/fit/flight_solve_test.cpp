// The flight fit's reweighted-moments solve reaches the minimum Ceres reaches with a HuberLoss on
// every point's residual (written here from the model, independently of the solver's algebra),
// with all terms free and with terms held; and its information equals Σ w·JᵀJ by differences.

#include <gtest/gtest.h>

#include <random>
#include <ceres/ceres.h>

#include "fit/flight_mag_solve.hpp"

using namespace imucal;
using detail::FlightParams;
using detail::FlightPoint;

namespace {

// raw = M⁻¹·(expected − k·u) − b, M = I + S (S symmetric).
Vec3 model_raw(const double* p, const FlightPoint& f) {
  Mat3 M;
  M << 1 + p[3], p[6], p[7], p[6], 1 + p[4], p[8], p[7], p[8], 1 + p[5];
  return M.inverse() * (f.expected - Vec3(p[9], p[10], p[11]) * f.current_a) - Vec3(p[0], p[1], p[2]);
}

struct PointResidual {
  const FlightPoint* f;
  template <class T>
  bool operator()(const T* p, T* r) const {
    Eigen::Matrix<T, 3, 3> M;
    M << T(1) + p[3], p[6], p[7], p[6], T(1) + p[4], p[8], p[7], p[8], T(1) + p[5];
    const Eigen::Matrix<T, 3, 1> e = f->expected.cast<T>() - Eigen::Matrix<T, 3, 1>(p[9], p[10], p[11]) * T(f->current_a);
    const Eigen::Matrix<T, 3, 1> raw = M.inverse() * e - Eigen::Matrix<T, 3, 1>(p[0], p[1], p[2]);
    for (int i = 0; i < 3; ++i) r[i] = raw[i] - T(f->raw[i]);
    return true;
  }
};

FlightParams ceres_huber(const std::vector<FlightPoint>& pts, const detail::FlightMask& free, double huber, FlightParams p) {
  ceres::Problem::Options po;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  ceres::HuberLoss loss(huber);
  for (const FlightPoint& f : pts)
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PointResidual, 3, 12>(new PointResidual{&f}), &loss, p.data());
  std::vector<int> held;
  for (int i = 0; i < 12; ++i)
    if (!free[static_cast<std::size_t>(i)]) held.push_back(i);
  if (!held.empty()) problem.SetManifold(p.data(), new ceres::SubsetManifold(12, held));
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = 200;
  so.function_tolerance = 1e-16, so.gradient_tolerance = 1e-20, so.parameter_tolerance = 1e-16;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  return p;
}

// A flight's points: the field turned through a banked flight, a current that varies, noise of
// 3 mG and one point in twenty a disturbance far outside the Huber scale.
std::vector<FlightPoint> simulated(unsigned seed, const FlightParams& truth, bool banked) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, 0.003);
  std::uniform_real_distribution<double> uni(0, 1);
  const Vec3 field_ned(0.22, 0.05, -0.52);
  std::vector<FlightPoint> pts;
  for (int i = 0; i < 3000; ++i) {
    const double yaw = 2 * M_PI * uni(rng), tilt = banked ? 0.6 * (uni(rng) - 0.5) : 0.05 * (uni(rng) - 0.5);
    const Eigen::Quaterniond q(Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * Eigen::AngleAxisd(tilt, Vec3::UnitX()));
    FlightPoint f;
    f.expected = q.conjugate() * field_ned;
    f.current_a = 40 * uni(rng);
    f.raw = model_raw(truth.data(), f) + Vec3(noise(rng), noise(rng), noise(rng));
    if (i % 20 == 7) f.raw += Vec3(0.2 * uni(rng), -0.3 * uni(rng), 0.15);
    pts.push_back(f);
  }
  return pts;
}

const FlightParams kTruth = {0.12, -0.08, 0.21, 0.04, -0.03, 0.06, 0.02, -0.015, 0.01, 0.0012, -0.0008, 0.002};

}  // namespace

TEST(FlightSolve, EqualsCeresHuberOnEveryPointAllFree) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const std::vector<FlightPoint> pts = simulated(seed, kTruth, true);
    detail::FlightMask free;
    free.fill(true);
    const FlightParams start{};
    const detail::FlightFit fit = detail::solve_flight_huber(pts, free, 0.02, start);
    const FlightParams want = ceres_huber(pts, free, 0.02, start);
    EXPECT_TRUE(fit.converged);
    for (std::size_t i = 0; i < 12; ++i) EXPECT_NEAR(fit.p[i], want[i], 1e-8) << "seed " << seed << " parameter " << i;
    // and the truth is near (the outliers did not pull it)
    for (std::size_t i = 0; i < 3; ++i) EXPECT_NEAR(fit.p[i], kTruth[i], 0.01) << i;
    ASSERT_GE(fit.cost_history.size(), 2u);
    for (std::size_t k = 1; k < fit.cost_history.size(); ++k) EXPECT_LE(fit.cost_history[k], fit.cost_history[k - 1]);
  }
}

TEST(FlightSolve, EqualsCeresHuberWithHeldTerms) {
  // Level flight: s_zz and k_z held (at values off the truth, as a log's calibration would be).
  const std::vector<FlightPoint> pts = simulated(5, kTruth, false);
  detail::FlightMask free;
  free.fill(true);
  free[5] = free[11] = free[7] = false;
  FlightParams start{};
  start[5] = 0.05, start[11] = 0.001, start[7] = -0.01;
  const detail::FlightFit fit = detail::solve_flight_huber(pts, free, 0.02, start);
  const FlightParams want = ceres_huber(pts, free, 0.02, start);
  for (std::size_t i = 0; i < 12; ++i) EXPECT_NEAR(fit.p[i], want[i], 1e-8) << "parameter " << i;
  EXPECT_EQ(fit.p[5], 0.05);
  EXPECT_EQ(fit.p[11], 0.001);
  EXPECT_EQ(fit.p[7], -0.01);
}

TEST(FlightSolve, InformationEqualsWeightedJacobianByDifferences) {
  const std::vector<FlightPoint> pts = simulated(9, kTruth, true);
  FlightParams p = kTruth;
  p[0] += 0.01, p[9] -= 0.0005;  // away from the minimum: some weights below one
  const double huber = 0.02;
  Eigen::Matrix<double, 12, 12> want = Eigen::Matrix<double, 12, 12>::Zero();
  double ss = 0;
  for (const FlightPoint& f : pts) {
    const Vec3 r = model_raw(p.data(), f) - f.raw;
    const double w = r.norm() <= huber ? 1.0 : huber / r.norm();
    Eigen::Matrix<double, 3, 12> J;
    for (int j = 0; j < 12; ++j) {
      FlightParams hi = p, lo = p;
      hi[static_cast<std::size_t>(j)] += 1e-6, lo[static_cast<std::size_t>(j)] -= 1e-6;
      J.col(j) = (model_raw(hi.data(), f) - model_raw(lo.data(), f)) / 2e-6;
    }
    want += w * J.transpose() * J;
    ss += w * r.squaredNorm();
  }
  const detail::FlightInformation got = detail::flight_information(pts, p, huber);
  EXPECT_NEAR(got.weighted_ss, ss, 1e-12 * ss);
  for (int a = 0; a < 12; ++a)
    for (int b = 0; b < 12; ++b) EXPECT_NEAR(got.jtj(a, b), want(a, b), 1e-6 * std::sqrt(want(a, a) * want(b, b))) << a << "," << b;
}
