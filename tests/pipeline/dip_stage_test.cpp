// Stage dip: the gravity-to-field angle over the poses equals 90 deg plus the inclination of the
// simulated field (computed here from its NED vector), and the WMM's expectation joins it.
#include <gtest/gtest.h>

#include "pipeline_fixture.hpp"

namespace imucal::test {
namespace {

TEST(DipStage, MeasuresTheSimulatedInclination) {
  Registry reg = Registry::with_builtins();
  const sim::Truth truth = sim::example_truth();
  const Vec3 f = sim::RecordingOptions{}.field_world_gauss;  // NED
  const double inclination_deg = std::atan2(f.z(), std::hypot(f.x(), f.y())) * 180 / M_PI;
  PipelineOptions o;
  o.accel.model = "misalign";
  o.mag.field_gauss = f.norm();
  PipelineRun run = run_of(reg, sphere_session(truth), o);
  run.plans = {SensorPlan{{SensorKind::kAccel, 0}}, SensorPlan{{SensorKind::kMag, 0}}};
  stages::feature_points(run);
  stages::fit(run);
  stages::dip(run);
  ASSERT_TRUE(run.result.dip);
  EXPECT_EQ(run.result.dip->poses, 24u);
  EXPECT_NEAR(run.result.dip->mean_deg, 90 + inclination_deg, 0.1);
  EXPECT_LT(run.result.dip->spread_deg, 0.2);
  EXPECT_FALSE(run.result.dip->expected_deg);
}

TEST(DipStage, NothingWithoutBothSensors) {
  Registry reg = Registry::with_builtins();
  PipelineRun run = run_of(reg, course_session(sim::example_truth()));
  run.plans = {SensorPlan{{SensorKind::kMag, 0}}};
  stages::fit(run);
  stages::dip(run);
  EXPECT_FALSE(run.result.dip);
}

}  // namespace
}  // namespace imucal::test
