// Stage decalibration: the log's own PX4 parameters undo a calibrated stream (checked against
// PX4's formula, corrected = scale * (raw - offset), written out here), a parameter file wins
// and records each value it used, and a stream that cannot be undone fails with the reason.
#include <gtest/gtest.h>

#include "pipeline_fixture.hpp"

namespace imucal::test {
namespace {

PipelineRun calibrated_run(const Registry& reg, const ParamSet& params) {
  PipelineRun run = run_of(reg, {});
  run.recording.log_info["firmware"] = "px4";
  run.recording.params = params;
  const SensorId id{SensorKind::kAccel, 0};
  run.recording.info[stream_key(id)] = StreamInfo{id, "sensor_combined", 0, 0, true};
  run.plans.push_back(SensorPlan{id});
  return run;
}

TEST(DecalibrateStage, LogParametersUndoThePx4Formula) {
  Registry reg = Registry::with_builtins();
  const ParamSet p{{"CAL_ACC0_ID", 1}, {"CAL_ACC0_XOFF", 0.12}, {"CAL_ACC0_YOFF", -0.05}, {"CAL_ACC0_ZOFF", 0.3},
                   {"CAL_ACC0_XSCALE", 1.01}, {"CAL_ACC0_YSCALE", 0.98}, {"CAL_ACC0_ZSCALE", 1.02}};
  PipelineRun run = calibrated_run(reg, p);
  stages::decalibrate(run);
  ASSERT_FALSE(run.plans[0].failed) << (run.result.failures.empty() ? "" : run.result.failures[0].error.message);
  const FirmwareCalibration* fc = run.decal_of(SensorId{SensorKind::kAccel, 0});
  ASSERT_NE(fc, nullptr);
  const Vec3 raw(0.4, -9.7, 1.3);
  const Vec3 corrected((raw.x() - 0.12) * 1.01, (raw.y() + 0.05) * 0.98, (raw.z() - 0.3) * 1.02);
  EXPECT_LT((fc->to_raw(corrected) - raw).norm(), 1e-9);
  bool said = false;
  for (const auto& w : run.result.warnings) said |= w.find("calibrated by the firmware; decalibrated with the log's own") != std::string::npos;
  EXPECT_TRUE(said);
}

TEST(DecalibrateStage, AParameterFileWinsAndRecordsWhatItUsed) {
  Registry reg = Registry::with_builtins();
  PipelineRun run = calibrated_run(reg, {});
  DecalParams d;
  d.origin = "cal.params";
  d.params = {{"CAL_ACC0_XOFF", 0.5}, {"CAL_ACC0_YOFF", 0}, {"CAL_ACC0_ZOFF", 0}, {"CAL_ACC0_XSCALE", 1}, {"CAL_ACC0_YSCALE", 1}, {"CAL_ACC0_ZSCALE", 1}};
  d.lines = {{"CAL_ACC0_XOFF", 3}};
  run.options.decal_params = d;
  stages::decalibrate(run);
  const FirmwareCalibration* fc = run.decal_of(SensorId{SensorKind::kAccel, 0});
  ASSERT_NE(fc, nullptr);
  EXPECT_LT((fc->to_raw(Vec3(1, 2, 3)) - Vec3(1.5, 2, 3)).norm(), 1e-12);
  ASSERT_TRUE(run.result.decal_params);
  EXPECT_EQ(run.result.decal_params->file, "cal.params");
  EXPECT_EQ(run.result.decal_params->values.at("CAL_ACC0_XOFF"), 0.5);
  EXPECT_EQ(run.result.decal_params->lines.at("CAL_ACC0_XOFF"), 3u);
}

TEST(DecalibrateStage, AStreamThatCannotBeUndoneFails) {
  Registry reg = Registry::with_builtins();
  PipelineRun run = calibrated_run(reg, {});  // no CAL_ACC0_* at all
  stages::decalibrate(run);
  EXPECT_TRUE(run.plans[0].failed);
  ASSERT_EQ(run.result.failures.size(), 1u);
  EXPECT_NE(run.result.failures[0].error.message.find("cannot undo it"), std::string::npos) << run.result.failures[0].error.message;
}

}  // namespace
}  // namespace imucal::test
