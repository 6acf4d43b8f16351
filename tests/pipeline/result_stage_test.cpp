// Stage result: a reason when nothing could be calibrated, naming what the input held, and each
// calibration's firmware slot and device id from the log's parameters.
#include <gtest/gtest.h>

#include "pipeline_fixture.hpp"

namespace imucal::test {
namespace {

TEST(ResultStage, NothingToCalibrateSaysWhatWasThere) {
  Registry reg = Registry::with_builtins();
  Streams s;
  s.gyr = course_session(sim::example_truth()).gyr;
  PipelineRun run = run_of(reg, s);
  const InputResult r = stages::result(run);
  ASSERT_EQ(r.failures.size(), 1u);
  EXPECT_NE(r.failures[0].error.message.find("nothing to calibrate"), std::string::npos);
  EXPECT_NE(r.failures[0].error.message.find("gyro0(" + std::to_string(s.gyr.size()) + " samples)"), std::string::npos)
      << r.failures[0].error.message;
}

TEST(ResultStage, DeviceIdFromTheLog) {
  Registry reg = Registry::with_builtins();
  PipelineRun run = run_of(reg, course_session(sim::example_truth()));
  run.recording.log_info["firmware"] = "px4";
  run.recording.params = {{"CAL_MAG0_ID", 396825}, {"CAL_MAG1_ID", 73225}};
  const SensorId id{SensorKind::kMag, 0};
  run.recording.stream_list = {StreamInfo{id, "sensor_mag", 1, 73225, false}};
  run.plans = {SensorPlan{id}};
  stages::fit(run);
  const InputResult r = stages::result(run);
  ASSERT_EQ(r.calibrations.size(), 1u);
  ASSERT_TRUE(r.calibrations[0].device);
  EXPECT_EQ(r.calibrations[0].device->slot, 1);
  EXPECT_EQ(r.calibrations[0].device->device_id, 73225u);
}

}  // namespace
}  // namespace imucal::test
