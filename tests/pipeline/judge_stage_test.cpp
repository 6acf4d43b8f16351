// Stage judge: every calibration gets its quality; the magnetometer's heading error uses the
// WMM's inclination where the field is known, else the dip the run measured, and says which.
#include <gtest/gtest.h>

#include "pipeline_fixture.hpp"

namespace imucal::test {
namespace {

PipelineRun fitted(const Registry& reg) {
  PipelineOptions o;
  o.mag.field_gauss = sim::RecordingOptions{}.field_world_gauss.norm();
  PipelineRun run = run_of(reg, course_session(sim::example_truth()), o);
  run.plans = {SensorPlan{{SensorKind::kAccel, 0}}, SensorPlan{{SensorKind::kMag, 0}}};
  stages::feature_points(run);
  stages::fit(run);
  return run;
}

TEST(JudgeStage, QualityFromTheMeasuredDip) {
  Registry reg = Registry::with_builtins();
  PipelineRun run = fitted(reg);
  ASSERT_EQ(run.result.calibrations.size(), 2u);
  stages::dip(run);
  stages::judge(run);
  for (const SensorResult& s : run.result.calibrations) ASSERT_TRUE(s.quality) << sensor_name(s.calibration.sensor);
  const Quality& mag = *run.result.calibrations[1].quality;
  EXPECT_EQ(mag.inclination_source, "measured");
  EXPECT_NEAR(mag.inclination_deg, run.result.dip->mean_deg - 90, 1e-9);
  EXPECT_GT(mag.heading_error_deg, 0);
  EXPECT_GT(run.result.calibrations[0].quality->tilt_error_deg, 0);
}

TEST(JudgeStage, QualityFromTheWmm) {
  Registry reg = Registry::with_builtins();
  PipelineRun run = fitted(reg);
  auto f = expected_field(GeoPosition{-35.3, 149.1, 600, 2020, "test"});
  ASSERT_TRUE(f);
  run.result.field = *f;
  stages::dip(run);
  stages::judge(run);
  const Quality& mag = *run.result.calibrations[1].quality;
  EXPECT_EQ(mag.inclination_source, "wmm");
  EXPECT_NEAR(mag.inclination_deg, f->I_deg, 1e-9);
  EXPECT_NEAR(*run.result.dip->expected_deg, 90 + f->I_deg, 1e-9);
}

}  // namespace
}  // namespace imucal::test
