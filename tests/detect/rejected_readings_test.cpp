// Impossible readings: the limits per unit, and a simulated hand session with a 1e308 and a
// 1e30 between holds that finds the same holds and the same calibration (within 1 sigma) as
// without them.
#include <gtest/gtest.h>

#include <cmath>

#include "hand_motion.hpp"
#include "imucal/imucal.hpp"

namespace imucal {
namespace {

TEST(RejectedReadings, BeyondTheUnitsLimitOrNotFiniteIsRemovedInOrder) {
  std::vector<Sample> v;
  for (int i = 0; i < 6; ++i) v.push_back(Sample{1000 * i, SensorId{SensorKind::kAccel, 1}, Vec3(0, 0, -9.8)});
  v[2].value.x() = 1e30;
  v[4].value.y() = NAN;
  v[5].value.z() = -9999;  // 1000 g: a crash can read this, keep it
  const RejectedReadings r = reject_impossible_readings(&v, SensorKind::kAccel, "m/s^2");
  EXPECT_EQ(r.count, 2u);
  EXPECT_EQ(r.of, 6u);
  EXPECT_EQ(r.first_index, 2u);
  EXPECT_EQ(r.first_t_us, 2000);
  EXPECT_EQ(r.sensor, (SensorId{SensorKind::kAccel, 1}));
  ASSERT_EQ(v.size(), 4u);
  EXPECT_EQ(v[2].t_us, 3000);
  EXPECT_EQ(v[3].t_us, 5000);
  EXPECT_NE(r.message().find("2 impossible readings of 6 rejected"), std::string::npos) << r.message();
  EXPECT_NE(r.message().find("first at t = 0.002 s: 1e+30"), std::string::npos) << r.message();
  // Raw counts of a 16-bit part are far inside 2^31; gauss and rad/s have their own limits.
  EXPECT_EQ(impossible_limit(SensorKind::kAccel, "counts"), 2147483648.0);
  EXPECT_EQ(impossible_limit(SensorKind::kMag, "gauss"), 100.0);
  EXPECT_EQ(impossible_limit(SensorKind::kGyro, "rad/s"), 1000.0);
  std::vector<Vec3> m = {Vec3(0.2, 0, 0.4), Vec3(0.2, 1e308, 0.4)};
  const RejectedReadings rm = reject_impossible_readings(&m, SensorId{SensorKind::kMag, 0}, "gauss");
  EXPECT_EQ(rm.count, 1u);
  EXPECT_NE(rm.message().find("first at reading 2"), std::string::npos) << rm.message();
}

TEST(RejectedReadings, RawCountsClaimedAsSiAreJudgedAsCounts) {
  // 16-bit counts (imu_tk, Xsens) given with the default m/s^2: not all impossible.
  std::vector<Sample> v;
  for (int i = 0; i < 100; ++i) v.push_back(Sample{i, SensorId{SensorKind::kAccel, 0}, Vec3(33108 + i, 33334, 36432)});
  v[50].value.y() = 1e30;
  EXPECT_EQ(effective_unit(v, SensorKind::kAccel, "m/s^2"), "counts");
  const RejectedReadings r = reject_impossible_readings(&v, SensorKind::kAccel, "m/s^2");
  EXPECT_EQ(r.count, 1u);
  EXPECT_EQ(r.unit, "counts");
  // Milligauss read as gauss (480 "gauss"): the units are wrong, but nothing is impossible.
  std::vector<Vec3> m(50, Vec3(300, -200, 310));
  EXPECT_EQ(reject_impossible_readings(&m, SensorId{SensorKind::kMag, 0}, "gauss").count, 0u);
  EXPECT_EQ(m.size(), 50u);
  EXPECT_EQ(effective_unit(std::vector<Vec3>(5, Vec3(0.2, 0, 0.4)), SensorKind::kMag, "gauss"), "gauss");
}

TEST(RejectedReadings, AStreamOfOnlyImpossibleReadingsIsAnErrorNotACrash) {
  const Registry reg = Registry::with_builtins();
  std::vector<Sample> v;
  for (int i = 0; i < 10; ++i) v.push_back(Sample{i, SensorId{SensorKind::kMag, 0}, Vec3(NAN, 0, 0)});
  auto r = calibrate_mag(reg, v, {});
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("no magnetometer samples; 10 impossible readings of 10 rejected"), std::string::npos)
      << r.error().message;
  std::vector<Vec3> w(10, Vec3(0, INFINITY, 0));
  auto q = calibrate_mag_vectors(reg, w, {});
  ASSERT_FALSE(q);
  EXPECT_NE(q.error().message.find("no magnetometer samples"), std::string::npos) << q.error().message;
}

struct Streams {
  std::vector<Sample> acc, gyr, mag;
};

Streams split(const std::vector<Sample>& all) {
  Streams s;
  for (const Sample& x : all)
    (x.id.kind == SensorKind::kAccel ? s.acc : x.id.kind == SensorKind::kGyro ? s.gyr : s.mag).push_back(x);
  return s;
}

// The sample of `v` nearest to t_s gets `value` in component `axis`.
void spike(std::vector<Sample>* v, double t_s, int axis, double value) {
  auto it = std::lower_bound(v->begin(), v->end(), static_cast<std::int64_t>(t_s * 1e6),
                             [](const Sample& s, std::int64_t t) { return s.t_us < t; });
  ASSERT_NE(it, v->end());
  it->value(axis) = value;
}

void expect_within_one_sigma(const SensorResult& clean, const SensorResult& got) {
  const Calibration& a = clean.calibration;
  ASSERT_EQ(a.params.size(), got.calibration.params.size());
  for (std::size_t k = 0; k < a.params.size(); ++k)
    EXPECT_LE(std::abs(got.calibration.params[k] - a.params[k]), a.sigma[k]) << a.param_names[k];
}

TEST(RejectedReadings, SpikesBetweenHoldsLeaveTheHoldsAndTheCalibration) {
  const Registry reg = Registry::with_builtins();
  sim::HandOptions o;
  o.seed = 12;
  o.tumble_s = 30;
  const sim::HandRecording rec = sim::simulate_hand_recording(sim::example_truth(), sim::course_directions(), o);
  ASSERT_GE(rec.holds.size(), 8u);
  const Streams clean = split(rec.samples);
  Streams bad = clean;
  // In the middle of the moves after the 3rd and the 6th hold (the simulator's truth).
  const double t1 = 0.5 * (rec.holds[2].t_end_s + rec.holds[3].t_begin_s);
  const double t2 = 0.5 * (rec.holds[5].t_end_s + rec.holds[6].t_begin_s);
  for (auto* v : {&bad.acc, &bad.gyr, &bad.mag}) {
    spike(v, t1, 0, 1e308);
    spike(v, t2, 2, 1e30);
  }
  auto a0 = calibrate_accel(reg, clean.acc, clean.gyr, {});
  auto a1 = calibrate_accel(reg, bad.acc, bad.gyr, {});
  ASSERT_TRUE(a0) << a0.error().message;
  ASSERT_TRUE(a1) << a1.error().message;
  ASSERT_EQ(a1->detection->intervals.size(), a0->detection->intervals.size());
  for (std::size_t i = 0; i < a0->detection->intervals.size(); ++i) {
    EXPECT_EQ(a1->detection->intervals[i].t_begin_us, a0->detection->intervals[i].t_begin_us) << i;
    EXPECT_EQ(a1->detection->intervals[i].t_end_us, a0->detection->intervals[i].t_end_us) << i;
  }
  EXPECT_DOUBLE_EQ(a1->detection->noise_floor, a0->detection->noise_floor);
  expect_within_one_sigma(*a0, *a1);
  ASSERT_EQ(a1->rejected.size(), 2u);  // the accelerometer's two and the gyro's two
  EXPECT_EQ(a1->rejected[0].count, 2u);
  EXPECT_EQ(a1->rejected[1].sensor.kind, SensorKind::kGyro);
  EXPECT_EQ(a1->rejected[1].count, 2u);
  EXPECT_TRUE(a0->rejected.empty());

  auto m0 = calibrate_mag(reg, clean.mag, {});
  auto m1 = calibrate_mag(reg, bad.mag, {});
  ASSERT_TRUE(m0) << m0.error().message;
  ASSERT_TRUE(m1) << m1.error().message;
  expect_within_one_sigma(*m0, *m1);
  ASSERT_EQ(m1->rejected.size(), 1u);
  EXPECT_EQ(m1->rejected[0].count, 2u);
  EXPECT_EQ(m1->samples_used, clean.mag.size() - 2);
}

}  // namespace
}  // namespace imucal
