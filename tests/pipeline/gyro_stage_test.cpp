// The gyroscope through the pipeline (--sensors gyro / accel,gyro): a person's simulated session
// with a known gyro scale, misalignment and drifting bias, written as CSV and calibrated as
// imucal-batch does; the truth is within 4 sigma, the accelerometer it needs is fitted but only
// reported when asked for, and a session without rotations says why it cannot.
#include <gtest/gtest.h>

#include "hand_motion.hpp"
#include "pipeline_fixture.hpp"

namespace imucal::test {
namespace {

Mat3 gyro_truth_M() {
  Mat3 T;
  T << 1, 0.004, -0.006, 0.003, 1, 0.005, -0.002, 0.007, 1;
  return T * Vec3(1.012, 0.985, 1.021).asDiagonal();
}

struct Session {
  std::string path;
  sim::HandRecording rec;
};

Session hand_session(std::uint64_t seed, const std::vector<Vec3>& dirs) {
  sim::HandOptions o;
  o.seed = seed;
  o.rate_hz = 200;
  o.tumble_s = 0;
  o.drop_prob = 0;  // one CSV row per time: every stream sampled together
  o.gyro_M = gyro_truth_M();
  o.gyro_bias_walk_rps_rts = 2e-5;
  Session s{tmp_path("gyro_stage_" + std::to_string(seed) + ".csv"), sim::simulate_hand_recording(sim::example_truth(), dirs, o)};
  write_text(s.path, csv_text(split_streams(s.rec.samples)));
  return s;
}

PipelineOptions gyro_options(std::vector<SensorKind> sensors) {
  PipelineOptions o;
  o.sensors = std::move(sensors);
  o.accel.model = "misalign";
  return o;
}

TEST(GyroStage, RecoversTheTruthAndReportsOnlyWhatWasAsked) {
  Registry reg = Registry::with_builtins();
  const Session s = hand_session(3, sim::sphere_directions(20));
  auto r = calibrate_input(reg, s.path, gyro_options({SensorKind::kGyro}));
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_EQ(r->calibrations.size(), 1u) << (r->failures.empty() ? "" : r->failures[0].error.message);
  const SensorResult& g = r->calibrations[0];
  EXPECT_EQ(g.calibration.sensor.kind, SensorKind::kGyro);
  ASSERT_TRUE(g.gyro);
  EXPECT_GE(g.gyro->transitions.size(), 15u);
  EXPECT_LT(g.after.rms, g.before.rms);
  const std::vector<double> truth =
      (*reg.model("gyro_misalign"))->from_affine(Affine{gyro_truth_M(), -s.rec.gyro_bias_mean_rps});
  const auto names = g.calibration.param_names;
  for (std::size_t k = 0; k < truth.size(); ++k)
    EXPECT_LT(std::abs(g.calibration.params[k] - truth[k]), 4 * g.calibration.sigma[k]) << names[k];

  auto both = calibrate_input(reg, s.path, gyro_options({SensorKind::kAccel, SensorKind::kGyro}));
  ASSERT_TRUE(both);
  ASSERT_EQ(both->calibrations.size(), 2u);
  EXPECT_EQ(both->calibrations[0].calibration.sensor.kind, SensorKind::kAccel);
  EXPECT_EQ(both->calibrations[1].calibration.affine.M, g.calibration.affine.M);  // the same fit either way
  auto none = calibrate_input(reg, s.path, PipelineOptions{});
  ASSERT_TRUE(none);
  for (const SensorResult& c : none->calibrations) EXPECT_NE(c.calibration.sensor.kind, SensorKind::kGyro);  // only when named
}

TEST(GyroStage, WithoutRotationsBetweenHoldsSaysWhy) {
  Registry reg = Registry::with_builtins();
  const Session s = hand_session(4, {Vec3(0, 0, -1), Vec3(0, 0, -1), Vec3(0, 0, -1)});
  auto r = calibrate_input(reg, s.path, gyro_options({SensorKind::kGyro}));
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_TRUE(r->calibrations.empty());
  ASSERT_EQ(r->failures.size(), 1u);
  EXPECT_EQ(r->failures[0].sensor.kind, SensorKind::kGyro);
  EXPECT_NE(r->failures[0].error.message.find("gyro0: needs accel0's holds and calibration"), std::string::npos)
      << r->failures[0].error.message;
}

}  // namespace
}  // namespace imucal::test
