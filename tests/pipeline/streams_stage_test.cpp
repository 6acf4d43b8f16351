// Stage stream selection: raw counts recognised, impossible readings removed and counted, thin
// streams refused with the reason, a calibrated stream left out where a raw one exists, given
// poses replacing samples, and only the sensors asked for.
#include <gtest/gtest.h>

#include "pipeline_fixture.hpp"

namespace imucal::test {
namespace {

TEST(StreamsStage, OnePlanPerSensorAskedFor) {
  Registry reg = Registry::with_builtins();
  const Streams s = course_session(sim::example_truth());
  PipelineRun run = run_of(reg, s);
  stages::select_streams(run);
  ASSERT_EQ(run.plans.size(), 2u);
  EXPECT_EQ(run.plans[0].id.kind, SensorKind::kAccel);
  EXPECT_EQ(run.plans[1].id.kind, SensorKind::kMag);
  PipelineRun only_mag = run_of(reg, s);
  only_mag.options.sensors = {SensorKind::kMag};
  stages::select_streams(only_mag);
  ASSERT_EQ(only_mag.plans.size(), 1u);
  EXPECT_EQ(only_mag.plans[0].id.kind, SensorKind::kMag);
}

TEST(StreamsStage, CountsAndImpossibleReadings) {
  Registry reg = Registry::with_builtins();
  Streams s = course_session(sim::example_truth());
  for (Sample& x : s.acc) x.value *= 2048.0 / 9.80665;  // a 16 g range in counts
  s.mag[500].value.x() = 1e308;
  s.mag[900].value.y() = NAN;
  PipelineRun run = run_of(reg, s);
  stages::select_streams(run);
  EXPECT_EQ(run.options.accel.raw_unit, "counts");
  EXPECT_EQ(run.options.mag.raw_unit, "gauss");
  const auto& rr = run.impossible.at(stream_key(SensorId{SensorKind::kMag, 0}));
  EXPECT_EQ(rr.count, 2u);
  EXPECT_EQ(run.recording.stream(SensorId{SensorKind::kMag, 0}).size(), s.mag.size() - 2);
}

TEST(StreamsStage, ThinAndCalibratedStreams) {
  Registry reg = Registry::with_builtins();
  Streams s = course_session(sim::example_truth());
  PipelineRun run = run_of(reg, s);
  run.recording.format = "ulog";
  // accel0 raw and full, accel1 calibrated by the firmware (left out: a raw one exists), mag0 thin.
  run.recording.streams[stream_key(SensorId{SensorKind::kAccel, 1})] = s.acc;
  run.recording.streams[stream_key(SensorId{SensorKind::kMag, 0})].resize(50);
  run.recording.info[stream_key(SensorId{SensorKind::kAccel, 0})] = StreamInfo{{SensorKind::kAccel, 0}, "sensor_accel", 0, 1, false};
  run.recording.info[stream_key(SensorId{SensorKind::kAccel, 1})] = StreamInfo{{SensorKind::kAccel, 1}, "sensor_combined", 0, 0, true};
  run.recording.info[stream_key(SensorId{SensorKind::kMag, 0})] = StreamInfo{{SensorKind::kMag, 0}, "sensor_mag", 0, 2, false};
  stages::select_streams(run);
  ASSERT_EQ(run.plans.size(), 1u);
  EXPECT_EQ(run.plans[0].id, (SensorId{SensorKind::kAccel, 0}));
  ASSERT_EQ(run.result.failures.size(), 1u);
  EXPECT_EQ(run.result.failures[0].sensor, (SensorId{SensorKind::kMag, 0}));
  EXPECT_NE(run.result.failures[0].error.message.find("50 samples at 100 Hz, too few to calibrate: log sensor_mag at full rate"),
            std::string::npos)
      << run.result.failures[0].error.message;
}

TEST(StreamsStage, GivenPosesMakeAnAccelerometerPlan) {
  Registry reg = Registry::with_builtins();
  PipelineRun run = run_of(reg, {});
  for (int i = 0; i < 6; ++i) run.recording.features.push_back(GivenFeature{{SensorKind::kAccel, 0}, Vec3::UnitX(), 0, i});
  stages::select_streams(run);
  ASSERT_EQ(run.plans.size(), 1u);
  EXPECT_TRUE(run.plans[0].given_points);
}

}  // namespace
}  // namespace imucal::test
