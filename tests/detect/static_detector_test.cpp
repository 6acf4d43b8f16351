#include <gtest/gtest.h>

#include "detail/hold_words.hpp"
#include "imucal/imucal.hpp"
#include "simulate.hpp"

namespace imucal {
namespace {

std::vector<Sample> of_kind(const std::vector<Sample>& all, SensorKind k) {
  std::vector<Sample> v;
  for (const Sample& s : all)
    if (s.id.kind == k) v.push_back(s);
  return v;
}

TEST(StaticDetector, FindsEveryHoldOfASimulatedSession) {
  sim::RecordingOptions o;
  o.tumble_s = 30;
  const auto all = sim::simulate_recording(sim::example_truth(), sim::course_directions(), o);
  const auto acc = of_kind(all, SensorKind::kAccel), gyr = of_kind(all, SensorKind::kGyro);
  for (bool with_gyro : {true, false}) {
    const StaticDetection d = detect_static(acc, with_gyro ? gyr : std::vector<Sample>{}, {});
    ASSERT_EQ(d.intervals.size(), 10u) << "gyro " << with_gyro;
    for (std::size_t i = 0; i < 10; ++i) {
      // Each hold is 4 s starting after i moves of 2 s; the detection lies inside it. Without
      // a gyro, the first 0.2 deg of a move (2-3 samples here) is below the accelerometer's
      // noise, so the edges may reach that far; the gyro sees the move at once.
      const double start = i * 6.0, end = start + 4.0, slack = with_gyro ? 0.001 : 0.035;
      EXPECT_GE(d.intervals[i].t_begin_us * 1e-6, start - slack);
      EXPECT_LE(d.intervals[i].t_end_us * 1e-6, end + slack);
      EXPECT_GT((d.intervals[i].t_end_us - d.intervals[i].t_begin_us) * 1e-6, 3.5);
    }
  }
}

TEST(StaticDetector, SlowRotationIsNotAHold) {
  // A turn at 1 deg/s for 20 s: low variance, but the reading rotates.
  std::vector<Sample> acc;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0, 0.02);
  for (int k = 0; k < 3000; ++k) {
    const double t = k * 0.01;
    Vec3 f(0, 0, -9.80665);
    if (t >= 5 && t < 25) {
      const double a = (t - 5) * M_PI / 180.0;
      f = Vec3(9.80665 * std::sin(a), 0, -9.80665 * std::cos(a));
    } else if (t >= 25) {
      f = Vec3(9.80665 * std::sin(20 * M_PI / 180), 0, -9.80665 * std::cos(20 * M_PI / 180));
    }
    acc.push_back({static_cast<std::int64_t>(std::llround(t * 1e6)), {}, f + Vec3(n(rng), n(rng), n(rng))});
  }
  const StaticDetection d = detect_static(acc, {}, {});
  for (const auto& iv : d.intervals) {
    // No detected hold may lie inside the turn.
    EXPECT_TRUE(iv.t_end_us <= 5.6e6 || iv.t_begin_us >= 24.4e6) << iv.t_begin_us << " " << iv.t_end_us;
  }
  EXPECT_EQ(d.intervals.size(), 2u);
}

TEST(StaticDetector, ThresholdsAdaptToRawCounts) {
  // The same session in raw counts (scale 1/414, offset 33000) is detected the same way.
  sim::Truth t = sim::example_truth();
  t.accel.M = Mat3::Identity() / 414.0;
  t.accel.b = Vec3(-33000, -33300, -32800);
  sim::RecordingOptions o;
  o.accel_noise = 3.3;
  o.tumble_s = 10;
  const auto all = sim::simulate_recording(t, sim::course_directions(), o);
  const StaticDetection d = detect_static(of_kind(all, SensorKind::kAccel), of_kind(all, SensorKind::kGyro), {});
  EXPECT_EQ(d.intervals.size(), 10u);
}

TEST(StaticOptions, InvalidOptionsExplainThemselves) {
  StaticOptions o;
  o.window_s = 0;
  std::string why;
  EXPECT_FALSE(o.is_valid(&why));
  EXPECT_NE(why.find("window_s"), std::string::npos);
}

// A hold refused as short never reads as long enough: 1.46 s of 1.5 s once said "1.5 s of 1.5 s".
TEST(HoldWords, ShortHoldIsRoundedDown) {
  EXPECT_EQ(detail::short_hold_event(1.46, 1.5), "hold too short: still for 1.4 s of 1.5 s; hold each pose longer");
  EXPECT_EQ(detail::short_hold_event(0.999, 1.25), "hold too short: still for 0.9 s of 1.25 s; hold each pose longer");
}

}  // namespace
}  // namespace imucal
