// Stage feature points: a point per simulated hold, at the raw reading the truth predicts there;
// given poses used as they are; a recording with no hold fails and, asked for diagnostics,
// keeps what the detector refused.
#include <gtest/gtest.h>

#include "pipeline_fixture.hpp"

namespace imucal::test {
namespace {

TEST(FeaturesStage, APointPerHoldAtTheTruth) {
  Registry reg = Registry::with_builtins();
  const sim::Truth truth = sim::example_truth();
  PipelineRun run = run_of(reg, course_session(truth));
  run.plans.push_back(SensorPlan{{SensorKind::kAccel, 0}});
  stages::feature_points(run);
  ASSERT_FALSE(run.plans[0].failed);
  const std::vector<FeaturePoint>& pts = run.plans[0].points;
  ASSERT_EQ(pts.size(), sim::course_directions().size());
  ASSERT_TRUE(run.plans[0].detection);
  // Each hold's mean, calibrated by the truth, is gravity along that pose's direction.
  const std::vector<Vec3> dirs = sim::course_directions();
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Vec3 f = truth.accel.apply(pts[i].mean);
    EXPECT_NEAR(f.norm(), 9.80665, 0.01) << i;
    EXPECT_LT(std::acos(std::min(1.0, f.normalized().dot(dirs[i].normalized()))) * 180 / M_PI, 0.2) << i;
  }
}

TEST(FeaturesStage, GivenPosesAreThePoints) {
  Registry reg = Registry::with_builtins();
  PipelineRun run = run_of(reg, {});
  for (int i = 0; i < 6; ++i) run.recording.features.push_back(GivenFeature{{SensorKind::kAccel, 0}, Vec3(i, 0, 9.8), 0, i});
  run.recording.features.push_back(GivenFeature{{SensorKind::kAccel, 1}, Vec3(1, 1, 1), 0, 6});
  run.plans.push_back(SensorPlan{{SensorKind::kAccel, 0}, std::nullopt, true});
  stages::feature_points(run);
  ASSERT_EQ(run.plans[0].points.size(), 6u);
  EXPECT_EQ(run.plans[0].points[3].mean, Vec3(3, 0, 9.8));
}

TEST(FeaturesStage, NoHoldFailsWithTheDetectorsReasons) {
  Registry reg = Registry::with_builtins();
  Streams s = course_session(sim::example_truth());
  keep_turning(&s);
  PipelineRun run = run_of(reg, s);
  run.options.diagnostics = true;
  run.plans.push_back(SensorPlan{{SensorKind::kAccel, 0}});
  stages::feature_points(run);
  EXPECT_TRUE(run.plans[0].failed);
  ASSERT_EQ(run.result.failures.size(), 1u);
  EXPECT_NE(run.result.failures[0].error.message.find("no still periods found"), std::string::npos);
  EXPECT_TRUE(run.result.failures[0].detection.has_value());
}

}  // namespace
}  // namespace imucal::test
