// Stage plot data: nothing unless asked; then each stream subsampled to at most 3000 points with
// its holds, the magnetometer's residuals equal to |M (raw + b)| - target recomputed here, and
// the diagnostic figures of a sensor that failed.
#include <gtest/gtest.h>

#include "pipeline_fixture.hpp"

namespace imucal::test {
namespace {

TEST(PlotsStage, FiguresOfEachCalibration) {
  Registry reg = Registry::with_builtins();
  PipelineOptions o;
  o.mag.field_gauss = sim::RecordingOptions{}.field_world_gauss.norm();
  PipelineRun run = run_of(reg, course_session(sim::example_truth()), o);
  run.plans = {SensorPlan{{SensorKind::kAccel, 0}}, SensorPlan{{SensorKind::kMag, 0}}};
  stages::feature_points(run);
  stages::fit(run);
  stages::plot_data(run);
  for (const SensorResult& s : run.result.calibrations) EXPECT_FALSE(s.plot);
  run.options.plots = true;
  stages::plot_data(run);
  const SensorResult& acc = run.result.calibrations[0];
  const SensorResult& mag = run.result.calibrations[1];
  ASSERT_TRUE(acc.plot && mag.plot);
  EXPECT_LE(acc.plot->t_s.size(), 3001u);
  EXPECT_EQ(acc.plot->still_s.size(), acc.detection->intervals.size());
  EXPECT_EQ(acc.plot->pitch_g1_deg.size(), acc.points.size());
  ASSERT_FALSE(mag.plot->res_after.empty());
  for (std::size_t i = 0; i < mag.plot->raw.size(); i += 50)
    EXPECT_NEAR(mag.plot->res_after[i], mag.calibration.apply(mag.plot->raw[i]).norm() - *o.mag.field_gauss, 1e-12);
}

TEST(PlotsStage, AFailedSensorGetsItsDiagnosticFigures) {
  Registry reg = Registry::with_builtins();
  Streams s = course_session(sim::example_truth());
  keep_turning(&s);
  PipelineRun run = run_of(reg, s);
  run.options.plots = true;
  run.plans = {SensorPlan{{SensorKind::kAccel, 0}}};
  stages::feature_points(run);
  stages::plot_data(run);
  ASSERT_EQ(run.result.failures.size(), 1u);
  ASSERT_TRUE(run.result.failures[0].plot);
  EXPECT_FALSE(run.result.failures[0].plot->raw.empty());
  EXPECT_FALSE(run.result.failures[0].plot->directions.empty());
}

}  // namespace
}  // namespace imucal::test
