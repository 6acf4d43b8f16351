// The flight calibration of the compass against imucal-sim's truth over many seeds: the
// parameters the flight determines lie within 3σ of the truth (pulls), the lag is found, and
// level flight names the soft-iron term it cannot see (s_zz: the z axis sees a constant field;
// s_xz and s_yz show in the z axis as the heading turns).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fmt/format.h>

#include "flight.hpp"
#include "imucal/flight_mag.hpp"

using namespace imucal;

namespace {

struct Pulls {
  std::vector<double> z;
  double max_abs = 0;
  void add(double v) {
    z.push_back(v);
    max_abs = std::max(max_abs, std::abs(v));
  }
  double rms() const {
    double s = 0;
    for (double v : z) s += v * v;
    return std::sqrt(s / static_cast<double>(z.size()));
  }
  double within3() const {
    return static_cast<double>(std::count_if(z.begin(), z.end(), [](double v) { return std::abs(v) <= 3; })) /
           static_cast<double>(z.size());
  }
};

FlightMagResult fit(const sim::FlightRecording& r, const sim::FlightSpec& s) {
  FlightMagInput in;
  in.mag = r.mag, in.attitude = r.attitude, in.current = r.current, in.field_ned_gauss = s.field_ned_gauss, in.throttle = r.throttle;
  in.body_from_raw = sim::px4_body_from_compass(s);
  auto res = calibrate_mag_flight(in);
  if (res) {
    EXPECT_EQ(res->interference_source, s.interference);
  }
  EXPECT_TRUE(res.has_value()) << (res ? "" : res.error().message);
  return res ? *res : FlightMagResult{};
}

void check_pulls(const sim::FlightSpec& base, int seeds, const std::vector<std::string>& want_undetermined) {
  Pulls pulls;
  for (int seed = 1; seed <= seeds; ++seed) {
    sim::FlightSpec s = base;
    s.seed = static_cast<std::uint32_t>(seed);
    if (std::getenv("FLIGHT_ATT0")) s.att_noise_deg = 0;
    const sim::FlightRecording r = sim::simulate_flight(s);
    const FlightMagResult f = fit(r, s);
    ASSERT_EQ(f.params.size(), 12u);
    const std::vector<double> truth = r.truth.params();
    for (std::size_t i = 0; i < f.params.size(); ++i) {
      const bool held = std::find(f.undetermined.begin(), f.undetermined.end(), f.param_names[i]) != f.undetermined.end();
      if (held) {
        EXPECT_EQ(f.params[i], 0.0) << f.param_names[i];
        continue;
      }
      ASSERT_GT(f.sigma[i], 0) << f.param_names[i];
      pulls.add((f.params[i] - truth[i]) / f.sigma[i]);
      if (std::getenv("FLIGHT_DEBUG")) fmt::print("seed {} {} {:.5f} truth {:.5f} sigma {:.5f} z {:.2f}\n", seed, f.param_names[i], f.params[i], truth[i], f.sigma[i], pulls.z.back());
    }
    EXPECT_EQ(f.undetermined, want_undetermined) << "seed " << seed;
    if (std::getenv("FLIGHT_DEBUG")) fmt::print("seed {} lag {:.4f} truth {:.4f} rms {:.5f} used {} fast {}\n", seed, f.lag_s, r.truth.lag_s, f.rms_after_gauss, f.samples_used, f.dropped_fast);
    EXPECT_NEAR(f.lag_s, r.truth.lag_s, 0.01) << "seed " << seed;
    EXPECT_LT(f.rms_after_gauss, 0.3 * f.rms_before_gauss) << "seed " << seed;
  }
  fmt::print("pulls over {} seeds: {} parameters, rms {:.2f}, max |z| {:.2f}, {:.1f}% within 3 sigma\n", seeds, pulls.z.size(),
             pulls.rms(), pulls.max_abs, 100 * pulls.within3());
  EXPECT_GE(pulls.within3(), 0.98);
  EXPECT_LT(pulls.max_abs, 4.5);
  EXPECT_GT(pulls.rms(), 0.6);
  EXPECT_LT(pulls.rms(), 1.5);
}

}  // namespace

TEST(FlightMag, LevelFlightRecoversTruthAndNamesTheUnseenSoftIron) {
  sim::FlightSpec s;  // level: bank 2°, pitch 1°; the truth has no s_zz
  check_pulls(s, 20, {"s_zz"});
}

TEST(FlightMag, BankedTurnsDetermineEverything) {
  sim::FlightSpec s;
  s.bank_deg = 35, s.pitch_deg = 12, s.soft_iron_zz = true;
  check_pulls(s, 20, {});
}

// A compass mounted turned (its readings and errors in its own axes; the firmware's rotation
// given): the truth in the compass's axes. Rolled 90° on a banked flight, everything; turned 45°
// in yaw with a board trim of a degree or two in level flight, s_zz stays unseen as unturned.
TEST(FlightMag, ARotatedCompassIsFittedInItsOwnAxes) {
  sim::FlightSpec banked;
  banked.bank_deg = 35, banked.pitch_deg = 12, banked.soft_iron_zz = true;
  banked.px4_mag_rot = 16;  // ROTATION_ROLL_90
  check_pulls(banked, 20, {});
  sim::FlightSpec level;
  level.px4_mag_rot = 1;  // ROTATION_YAW_45
  level.px4_board_off_deg = Vec3(1.5, -0.75, 2.0);
  check_pulls(level, 20, {"s_zz"});
}

// No current logged: the interference follows the throttle (gauss per unit throttle 0..1).
TEST(FlightMag, ThrottleTakesTheCurrentsPlaceAndRecoversTheTruth) {
  sim::FlightSpec s;
  s.interference = "throttle";
  check_pulls(s, 20, {"s_zz"});
}

TEST(FlightMag, CurrentIsPreferredOverThrottle) {
  sim::FlightSpec s;
  s.seed = 3;
  const sim::FlightRecording r = sim::simulate_flight(s);
  ASSERT_FALSE(r.current.empty());
  ASSERT_FALSE(r.throttle.empty());
  const FlightMagResult f = fit(r, s);
  EXPECT_EQ(f.interference_source, "current");
}

TEST(FlightMag, RefusesWithoutAttitude) {
  sim::FlightSpec s;
  const sim::FlightRecording r = sim::simulate_flight(s);
  FlightMagInput in;
  in.mag = r.mag, in.current = r.current, in.field_ned_gauss = s.field_ned_gauss;
  auto res = calibrate_mag_flight(in);
  ASSERT_FALSE(res.has_value());
  EXPECT_NE(res.error().message.find("attitude"), std::string::npos);
}

TEST(FlightMag, ConstantCurrentLeavesTheInterferenceUndetermined) {
  sim::FlightSpec s;
  s.bank_deg = 35, s.pitch_deg = 12, s.soft_iron_zz = true;
  sim::FlightRecording r = sim::simulate_flight(s);
  for (CurrentSample& c : r.current) c.current_a = 15;
  r.throttle.clear();
  const FlightMagResult f = fit(r, s);
  for (const char* k : {"k_x", "k_y", "k_z"})
    EXPECT_NE(std::find(f.undetermined.begin(), f.undetermined.end(), k), f.undetermined.end()) << k;
}

// A current sensor that logs 0 A throughout: the logged throttle carries the load instead. The
// simulator's throttle is current/40, so the truth per unit throttle is 40 × the truth per A.
TEST(FlightMag, ACurrentThatNeverChangesGivesWayToTheThrottle) {
  sim::FlightSpec s;
  s.seed = 5;
  sim::FlightRecording r = sim::simulate_flight(s);
  for (CurrentSample& c : r.current) c.current_a = 0;
  FlightMagInput in;
  in.mag = r.mag, in.attitude = r.attitude, in.current = r.current, in.field_ned_gauss = s.field_ned_gauss, in.throttle = r.throttle;
  auto f = calibrate_mag_flight(in);
  ASSERT_TRUE(f.has_value()) << f.error().message;
  EXPECT_EQ(f->interference_source, "throttle");
  const std::vector<double> truth = r.truth.params();
  for (std::size_t i = 9; i < 12; ++i) EXPECT_NEAR(f->params[i], 40 * truth[i], 4 * f->sigma[i]) << f->param_names[i];
}

// What level flight cannot see stays at the log's own calibration, not at identity.
TEST(FlightMag, HeldTermsStayAtTheLogsCalibration) {
  sim::FlightSpec s;
  s.seed = 2;
  const sim::FlightRecording r = sim::simulate_flight(s);
  FlightMagInput in;
  in.mag = r.mag, in.attitude = r.attitude, in.current = r.current, in.field_ned_gauss = s.field_ned_gauss, in.throttle = r.throttle;
  Affine logged;
  logged.M(2, 2) = 1.05, logged.M(0, 1) = logged.M(1, 0) = 0.01;
  logged.b = Vec3(0.1, -0.2, 0.05);
  in.log_calibration = logged;
  auto f = calibrate_mag_flight(in);
  ASSERT_TRUE(f.has_value()) << f.error().message;
  ASSERT_EQ(f->undetermined, std::vector<std::string>{"s_zz"});
  EXPECT_TRUE(f->held_at_log);
  EXPECT_NEAR(f->params[5], 0.05, 1e-12);
  EXPECT_NEAR(f->affine.M(2, 2), 1.05, 1e-12);
  // A log calibration with a rotation in M cannot be held by a symmetric soft iron: identity.
  logged.M = Eigen::AngleAxisd(0.3, Vec3::UnitZ()).toRotationMatrix();
  in.log_calibration = logged;
  auto g = calibrate_mag_flight(in);
  ASSERT_TRUE(g.has_value());
  EXPECT_FALSE(g->held_at_log);
  EXPECT_DOUBLE_EQ(g->params[5], 0.0);
  // ... unless that rotation is the compass's mounting: the firmware's R·(I + S) holds at S.
  sim::FlightSpec rolled = s;
  rolled.px4_mag_rot = 16;  // ROTATION_ROLL_90
  const Mat3 R = sim::px4_body_from_compass(rolled);
  const sim::FlightRecording rr = sim::simulate_flight(rolled);
  in.mag = rr.mag, in.attitude = rr.attitude, in.current = rr.current;
  in.body_from_raw = R;
  logged.M = Mat3::Identity();
  logged.M(1, 1) = 1.04, logged.M(0, 2) = logged.M(2, 0) = 0.01;
  logged.M = R * logged.M;
  in.log_calibration = logged;
  auto h = calibrate_mag_flight(in);
  ASSERT_TRUE(h.has_value()) << h.error().message;
  ASSERT_EQ(h->undetermined, std::vector<std::string>{"s_yy"});
  EXPECT_TRUE(h->held_at_log);
  EXPECT_NEAR(h->params[4], 0.04, 1e-12);
}

// The reading selection runs in two halves on two threads for long flights, and the lag search's
// solves in parallel: the result is the one thread's, bit for bit.
TEST(FlightMag, TwoThreadsGiveWhatOneGives) {
  sim::FlightSpec s;
  s.seed = 41, s.duration_s = 900;  // 45 000 readings: above the size the selection splits at
  const sim::FlightRecording r = sim::simulate_flight(s);
  ASSERT_GT(r.mag.size(), 40000u);
  FlightMagInput in;
  in.mag = r.mag, in.attitude = r.attitude, in.current = r.current, in.field_ned_gauss = s.field_ned_gauss, in.throttle = r.throttle;
  FlightMagOptions one;
  one.max_rate_rad_s = 0.1;  // so the turns drop some readings on either side of the split
  FlightMagOptions two = one;
  two.threads = 2;
  auto a = calibrate_mag_flight(in, one);
  auto b = calibrate_mag_flight(in, two);
  ASSERT_TRUE(a && b);
  EXPECT_EQ(a->params, b->params);
  EXPECT_EQ(a->sigma, b->sigma);
  EXPECT_EQ(a->lag_s, b->lag_s);
  EXPECT_EQ(a->dropped_fast, b->dropped_fast);
  EXPECT_EQ(a->dropped_no_attitude, b->dropped_no_attitude);
  EXPECT_EQ(a->samples_used, b->samples_used);
  EXPECT_GT(a->dropped_fast, 0u);  // the split counted something on both sides
}

// Non-finite currents are left out, not carried into the fit as a NaN cost that looks converged.
TEST(FlightMag, NonFiniteCurrentsAreLeftOut) {
  sim::FlightSpec s;
  s.seed = 43;
  sim::FlightRecording r = sim::simulate_flight(s);
  ASSERT_GT(r.current.size(), 10u);
  for (std::size_t i = 0; i < r.current.size(); i += 7) r.current[i].current_a = std::nan("");
  const FlightMagResult f = fit(r, s);
  EXPECT_TRUE(f.converged);
  for (double p : f.params) EXPECT_TRUE(std::isfinite(p));
}
