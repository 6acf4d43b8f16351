// Stage fit: both sensors of a simulated session recovered close to the truth (the session's
// noise makes sigma about 1e-3 for b and 3e-4 for M), with the firmware calibration undone first
// where the plan has one.
#include <gtest/gtest.h>

#include "pipeline_fixture.hpp"

namespace imucal::test {
namespace {

void expect_close(const SensorResult& r, const Affine& truth) {
  const Calibration& c = r.calibration;
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(c.affine.b(i), truth.b(i), 0.01) << "b" << i;
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(c.affine.M(i, j), truth.M(i, j), 0.002) << "M" << i << j;
  }
}

TEST(FitStage, RecoversBothSensors) {
  Registry reg = Registry::with_builtins();
  const sim::Truth truth = sim::example_truth();
  PipelineOptions o;
  o.accel.model = "misalign";
  o.mag.field_gauss = sim::RecordingOptions{}.field_world_gauss.norm();
  PipelineRun run = run_of(reg, sphere_session(truth), o);
  run.plans = {SensorPlan{{SensorKind::kAccel, 0}}, SensorPlan{{SensorKind::kMag, 0}}};
  stages::feature_points(run);
  stages::fit(run);
  ASSERT_EQ(run.result.calibrations.size(), 2u) << (run.result.failures.empty() ? "" : run.result.failures[0].error.message);
  const SensorResult& acc = run.result.calibrations[0];
  const SensorResult& mag = run.result.calibrations[1];
  EXPECT_EQ(acc.calibration.sensor.kind, SensorKind::kAccel);
  ASSERT_TRUE(acc.detection);
  EXPECT_EQ(acc.points.size(), 24u);
  expect_close(acc, truth.accel);
  expect_close(mag, truth.mag);
}

TEST(FitStage, UndoesThePlansFirmwareCalibration) {
  Registry reg = Registry::with_builtins();
  const sim::Truth truth = sim::example_truth();
  Streams s = course_session(truth);
  // The firmware applied offsets b0 (logged = raw + b0): the fit must see raw again.
  FirmwareCalibration fc;
  fc.sensor = {SensorKind::kMag, 0};
  fc.forward.b = Vec3(0.05, -0.02, 0.1);
  for (Sample& x : s.mag) x.value = fc.forward.apply(x.value);
  PipelineOptions o;
  o.mag.field_gauss = sim::RecordingOptions{}.field_world_gauss.norm();
  PipelineRun run = run_of(reg, s, o);
  run.plans = {SensorPlan{{SensorKind::kMag, 0}, fc}};
  stages::fit(run);
  ASSERT_EQ(run.result.calibrations.size(), 1u);
  expect_close(run.result.calibrations[0], truth.mag);
}

}  // namespace
}  // namespace imucal::test
