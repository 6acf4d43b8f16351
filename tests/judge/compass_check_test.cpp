// The compass check on its own: ArduPilot's rotation table against facts stated independently of
// Euler angles (its hand-written rotate() cases), ArduPilot's consistency limits, the rotation
// search on synthetic compasses, and the heading against the yaw.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "imucal/compass_check.hpp"
#include "imucal/flight_heading.hpp"
#include "imucal/flight_mag.hpp"

using namespace imucal;

namespace {

// A slow level flight turning through every heading, with a little roll and pitch.
std::vector<AttitudeSample> turning_flight(double seconds) {
  std::vector<AttitudeSample> a;
  for (double t = 0; t <= seconds; t += 0.04)
    a.push_back({static_cast<std::int64_t>(std::llround(t * 1e6)),
                 attitude_from_euler_deg(3 * std::sin(t / 5), 2 * std::sin(t / 7), std::fmod(6 * t, 360.0)), "ATT"});
  return a;
}

const Vec3 kField(0.2345, 0.0521, -0.5203);

// A compass that sees the field exactly (plus noise), mounted turned by `rotation_id`.
CompassInput compass(int instance, const std::vector<AttitudeSample>& att, int rotation_id, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, 0.003);
  const Mat3 Rt = ardupilot_rotation(rotation_id)->matrix().transpose();
  CompassInput c;
  c.id = SensorId{SensorKind::kMag, instance};
  for (const AttitudeSample& a : att) {
    const Vec3 body = a.body_to_ned.conjugate() * kField + Vec3(g(rng), g(rng), g(rng));
    c.raw.push_back(Sample{a.t_us, c.id, Rt * body});
  }
  c.calibrated = c.raw;
  return c;
}

}  // namespace

TEST(SensorRotations, MatchArduPilotsRotateCases) {
  const Vec3 v(1, 2, 3);
  auto rot = [&](int id) { return Vec3(ardupilot_rotation(id)->matrix() * v); };
  // ArduPilot's rotate(): YAW_90 x = -y, y = x; ROLL_180 y = -y, z = -z; ROLL_180_YAW_90 swaps x and y, z = -z;
  // PITCH_90 x = z, z = -x; ROLL_90 y = -z, z = y.
  EXPECT_NEAR((rot(2) - Vec3(-2, 1, 3)).norm(), 0, 1e-12);
  EXPECT_NEAR((rot(8) - Vec3(1, -2, -3)).norm(), 0, 1e-12);
  EXPECT_NEAR((rot(10) - Vec3(2, 1, -3)).norm(), 0, 1e-12);
  EXPECT_NEAR((rot(24) - Vec3(3, 2, -1)).norm(), 0, 1e-12);
  EXPECT_NEAR((rot(16) - Vec3(1, -3, 2)).norm(), 0, 1e-12);
  // ROLL_90_PITCH_68_YAW_293: ArduPilot writes its first row out: 0.1430, 0.3688, -0.9184.
  const Mat3 m = ardupilot_rotation(38)->matrix();
  EXPECT_NEAR(m(0, 0), 0.14304, 2e-3);
  EXPECT_NEAR(m(0, 1), 0.36878, 2e-3);
  EXPECT_NEAR(m(0, 2), -0.91845, 2e-3);
  EXPECT_EQ(ardupilot_rotations().size(), 44u);
  // PITCH_180_YAW_90: x = -y, y = -x, z = -z, the same case as ROLL_180_YAW_270 in ArduPilot's rotate().
  EXPECT_NEAR((rot(26) - Vec3(-2, -1, -3)).norm(), 0, 1e-12);
  EXPECT_EQ(ardupilot_rotation_of(ardupilot_rotation(26)->matrix())->id, 14);
  EXPECT_EQ(ardupilot_rotation_of(ardupilot_rotation(27)->matrix())->id, 10);
  EXPECT_EQ(ardupilot_rotation(44), nullptr);
}

TEST(CompassCheck, FindsEveryWrongRotationAgainstTheWmmVector) {
  const auto att = turning_flight(120);
  const CompassReference ref{att, kField};
  int tested = 0;
  for (const SensorRotation& r : ardupilot_rotations()) {
    if (r.id == 0 || r.id == 26 || r.id == 27 || r.id == 38 || r.id == 41) continue;
    std::vector<CompassInput> in{compass(0, att, 0, 1), compass(1, att, r.id, 2 + r.id)};
    in[1].slot = 1;
    const CompassReport rep = check_compasses(in, ref, "ardupilot");
    ASSERT_EQ(rep.rotations.size(), 2u);
    EXPECT_FALSE(rep.rotations[0].wrong) << r.name;
    EXPECT_TRUE(rep.rotations[1].wrong) << r.name;
    ASSERT_TRUE(rep.rotations[1].suggested_orient_id) << r.name;
    EXPECT_EQ(*rep.rotations[1].suggested_orient_id, r.id) << r.name;
    EXPECT_NE(rep.rotations[1].suggestion.find("COMPASS_ORIENT2 = " + std::to_string(r.id)), std::string::npos) << rep.rotations[1].suggestion;
    EXPECT_TRUE(rep.ranking[0].trusted);
    EXPECT_FALSE(rep.ranking[1].trusted) << r.name;
    EXPECT_EQ(rep.ranking[0].priority, 1);
    EXPECT_EQ(rep.ranking[1].priority, 0);
    ++tested;
  }
  EXPECT_EQ(tested, 39);
}

TEST(CompassCheck, CurrentOrientIsComposedIntoTheSuggestion) {
  // The log says COMPASS_ORIENT2 = YAW_90 but the compass needs YAW_180: logged readings are
  // then off by a further YAW_90.
  const auto att = turning_flight(120);
  std::vector<CompassInput> in{compass(0, att, 0, 1), compass(1, att, 2, 5)};
  in[1].slot = 1, in[1].orient_id = 2, in[1].orient_known = true;
  const CompassReport rep = check_compasses(in, CompassReference{att, kField}, "ardupilot");
  ASSERT_TRUE(rep.rotations[1].suggested_orient_id);
  EXPECT_EQ(*rep.rotations[1].suggested_orient_id, 4);
}

TEST(CompassCheck, CustomOrientGetsNoListedSuggestion) {
  const auto att = turning_flight(60);
  std::vector<CompassInput> in{compass(0, att, 0, 1), compass(1, att, 2, 5)};
  in[1].slot = 1, in[1].orient_id = 101, in[1].orient_known = true;
  const CompassReport rep = check_compasses(in, CompassReference{att, kField}, "ardupilot");
  EXPECT_TRUE(rep.rotations[1].wrong);
  EXPECT_FALSE(rep.rotations[1].suggested_orient_id);
  EXPECT_NE(rep.rotations[1].suggestion.find("custom COMPASS_ORIENT2 = 101"), std::string::npos) << rep.rotations[1].suggestion;
}

TEST(CompassCheck, ArduPilotsLimitsBetweenCompasses) {
  const auto att = turning_flight(60);
  // Without a reference: a compass turned by YAW_45 is 45 deg off in XY and its XY difference is
  // the chord 2·H·sin(22.5°); one turned by PITCH_7 passes all three limits; YAW_90 does not.
  const double H = std::hypot(kField.x(), kField.y());
  std::vector<CompassInput> y45{compass(0, att, 0, 1), compass(1, att, 1, 2)};
  const CompassReport a = check_compasses(y45, std::nullopt, "");
  ASSERT_EQ(a.pairs.size(), 1u);
  EXPECT_NEAR(a.pairs[0].xy_angle_deg.median, 45, 1.5);
  EXPECT_NEAR(a.pairs[0].xy_length_diff_gauss.median, 2 * H * std::sin(22.5 * M_PI / 180), 0.01);
  std::vector<CompassInput> p7{compass(0, att, 0, 1), compass(1, att, 41, 2)};
  const CompassReport a7 = check_compasses(p7, std::nullopt, "");
  EXPECT_TRUE(a7.pairs[0].consistent);
  EXPECT_EQ(a7.pairs[0].fail_fraction, 0);
  EXPECT_TRUE(a7.ranking[0].trusted && a7.ranking[1].trusted);
  std::vector<CompassInput> bad{compass(0, att, 0, 1), compass(1, att, 2, 2)};
  const CompassReport b = check_compasses(bad, std::nullopt, "px4");
  EXPECT_NEAR(b.pairs[0].xy_angle_deg.median, 90, 1.5);
  EXPECT_FALSE(b.pairs[0].consistent);
  // The rotation search against mag0 finds it too, and PX4's priorities follow.
  EXPECT_TRUE(b.rotations[1].wrong);
  EXPECT_EQ(b.rotations[1].reference, "mag0");
  EXPECT_EQ(*b.rotations[1].suggested_orient_id, 2);
  EXPECT_NE(std::find(b.suggestions.begin(), b.suggestions.end(), "CAL_MAG1_PRIO = 0"), b.suggestions.end());
  EXPECT_NE(std::find(b.suggestions.begin(), b.suggestions.end(), "CAL_MAG0_PRIO = 100"), b.suggestions.end());
}

TEST(CompassCheck, TooFewSamplesIsNoVerdict) {
  const auto att = turning_flight(0.2);
  std::vector<CompassInput> in{compass(0, att, 0, 1), compass(1, att, 2, 2)};
  const CompassReport rep = check_compasses(in, CompassReference{att, kField}, "");
  EXPECT_FALSE(rep.rotations[1].wrong);
  EXPECT_LT(rep.rotations[1].samples, 10u);
}

bool suggests(const CompassReport& r, const std::string& prefix) {
  return std::any_of(r.suggestions.begin(), r.suggestions.end(), [&](const std::string& s) { return s.rfind(prefix, 0) == 0; });
}

TEST(CompassCheck, NotCalibratedHereIsNoVerdictNeverUseZero) {
  // Both compasses see the field exactly (consistent with the WMM and each other) but were not
  // calibrated here (a 4-sample log): no verdict, and nothing to disable.
  const auto att = turning_flight(60);
  std::vector<CompassInput> in{compass(0, att, 0, 1), compass(1, att, 0, 2)};
  for (CompassInput& c : in) c.failed = "4 samples at 9.88 Hz, too few to calibrate";
  for (const bool with_ref : {true, false}) {
    const CompassReport rep = with_ref ? check_compasses(in, CompassReference{att, kField}, "") : check_compasses(in, std::nullopt, "");
    for (const CompassRank& k : rep.ranking) {
      EXPECT_FALSE(k.judged);
      EXPECT_FALSE(k.trusted);
      EXPECT_EQ(k.priority, 0);
      EXPECT_NE(k.why.find("too few to calibrate"), std::string::npos) << k.why;
    }
    EXPECT_FALSE(suggests(rep, "COMPASS_USE")) << with_ref;
    EXPECT_FALSE(suggests(rep, "CAL_MAG")) << with_ref;
    EXPECT_FALSE(suggests(rep, "COMPASS_PRIO")) << with_ref;
  }
  // Without the WMM vector, a calibrated compass beside one compared as logged has nothing
  // calibrated to be judged against: no verdict for it either.
  in[0].failed.clear();
  const CompassReport one = check_compasses(in, std::nullopt, "ardupilot");
  EXPECT_FALSE(one.ranking[0].judged);
  EXPECT_NE(one.ranking[0].why.find("no WMM vector"), std::string::npos) << one.ranking[0].why;
  EXPECT_FALSE(suggests(one, "COMPASS_USE"));
}

TEST(CompassCheck, FourCompassesSuggestOnlyArduPilotsThreeSlots) {
  const auto att = turning_flight(60);
  std::vector<CompassInput> in;
  for (int i = 0; i < 4; ++i) {
    in.push_back(compass(i, att, 0, 10 + static_cast<unsigned>(i)));
    in.back().slot = i, in.back().device_id = 1000 + static_cast<std::uint32_t>(i);
  }
  in[3].raw = in[0].raw;  // mag3 mounted turned by YAW_90: the rotation search still names it
  for (Sample& x : in[3].raw) x.value = ardupilot_rotation(2)->matrix().transpose() * x.value;
  in[3].calibrated = in[3].raw;
  const CompassReport rep = check_compasses(in, CompassReference{att, kField}, "ardupilot");
  for (int n = 1; n <= 3; ++n) EXPECT_TRUE(suggests(rep, "COMPASS_PRIO" + std::to_string(n) + "_ID = ")) << n;
  for (const std::string& s : rep.suggestions) {
    EXPECT_EQ(s.find("COMPASS_PRIO4"), std::string::npos) << s;
    EXPECT_EQ(s.find("COMPASS_USE4"), std::string::npos) << s;
    EXPECT_EQ(s.find("COMPASS_ORIENT4"), std::string::npos) << s;
  }
  EXPECT_TRUE(rep.rotations[3].wrong);
  EXPECT_FALSE(rep.ranking[3].trusted);
  EXPECT_TRUE(std::any_of(rep.notes.begin(), rep.notes.end(), [](const std::string& n) { return n.find("fourth") != std::string::npos; }));
}

TEST(FlightHeading, EqualsTheYawForTheExactFieldAndShiftsWithAYawError) {
  const auto att = turning_flight(60);
  const double decl_deg = std::atan2(kField.y(), kField.x()) * 180 / M_PI;
  std::vector<Sample> exact, turned;
  const Mat3 R5 = Eigen::AngleAxisd(-5 * M_PI / 180, Vec3::UnitZ()).toRotationMatrix();
  for (const AttitudeSample& a : att) {
    const Vec3 b = a.body_to_ned.conjugate() * kField;
    exact.push_back(Sample{a.t_us, SensorId{SensorKind::kMag, 0}, b});
    // Level-ish flight: a field turned by -5 deg about the body's z reads 5 deg more heading.
    turned.push_back(Sample{a.t_us, SensorId{SensorKind::kMag, 0}, R5 * b});
  }
  const HeadingStats e = heading_against_yaw(exact, att, decl_deg, 0);
  EXPECT_GT(e.n, 1000u);
  EXPECT_LT(e.rms_deg, 1e-6);
  const HeadingStats t = heading_against_yaw(turned, att, decl_deg, 0);
  EXPECT_NEAR(t.mean_deg, 5, 0.3);
  EXPECT_NEAR(t.rms_deg, 5, 0.3);
}
