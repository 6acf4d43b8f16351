// Several flights of one vehicle pooled (calibrate_mag_flights, --combine's fit) against
// imucal-sim's truth over many seeds: a level flight with a varying load leaves s_zz
// undetermined (its z axis sees a constant field), a flight of steep banks at a steady load
// leaves the interference undetermined (k·u is a constant offset); together they determine
// every term, the truth lies within 3σ, and each σ is smaller than either flight's alone.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fmt/format.h>

#include "flight.hpp"
#include "imucal/flight_mag.hpp"

using namespace imucal;

namespace {

bool has(const std::vector<std::string>& v, const std::string& x) { return std::find(v.begin(), v.end(), x) != v.end(); }

sim::FlightSpec level(std::uint32_t vehicle, std::uint32_t seed) {
  sim::FlightSpec s;  // bank 2°, pitch 1°; climbs and turns change the load
  s.vehicle_seed = vehicle, s.seed = seed, s.duration_s = 240;
  return s;
}

sim::FlightSpec banked_steady(std::uint32_t vehicle, std::uint32_t seed) {
  sim::FlightSpec s;
  s.bank_deg = 35, s.pitch_deg = 12, s.load_swing = 0;
  s.vehicle_seed = vehicle, s.seed = seed, s.duration_s = 240;
  return s;
}

FlightMagInput input_of(const sim::FlightRecording& r) {
  FlightMagInput in;
  in.mag = r.mag, in.attitude = r.attitude, in.current = r.current, in.field_ned_gauss = r.field_ned_gauss, in.throttle = r.throttle;
  return in;
}

}  // namespace

TEST(FlightCombine, TwoFlightsEachMissingATermTogetherDetermineAllAndHitTheTruth) {
  int beyond3 = 0, n = 0, smaller = 0, compared = 0;
  double ss = 0, max_abs = 0;
  for (std::uint32_t k = 1; k <= 20; ++k) {
    const std::uint32_t vehicle = 500 + k;
    const sim::FlightRecording a = sim::simulate_flight(level(vehicle, 2 * k));
    const sim::FlightRecording b = sim::simulate_flight(banked_steady(vehicle, 2 * k + 1));
    // One vehicle: the same errors in both flights (the simulator's truth, independent of motion).
    ASSERT_EQ(a.truth.params(), b.truth.params());
    ASSERT_NE(a.truth.params()[5], 0.0) << "the vehicle's s_zz";
    auto fa = calibrate_mag_flight(input_of(a));
    auto fb = calibrate_mag_flight(input_of(b));
    ASSERT_TRUE(fa && fb);
    EXPECT_TRUE(has(fa->undetermined, "s_zz")) << "level flight, vehicle " << vehicle;
    EXPECT_FALSE(has(fa->undetermined, "k_z")) << "level flight, vehicle " << vehicle;
    EXPECT_FALSE(has(fb->undetermined, "s_zz")) << "banked flight, vehicle " << vehicle;
    EXPECT_TRUE(has(fb->undetermined, "k_x") && has(fb->undetermined, "k_y") && has(fb->undetermined, "k_z")) << "steady load, vehicle " << vehicle;
    const std::vector<FlightMagInput> in = {input_of(a), input_of(b)};
    const std::vector<double> lags = {fa->lag_s, fb->lag_s};
    auto f = calibrate_mag_flights(in, lags);
    ASSERT_TRUE(f) << f.error().message;
    EXPECT_TRUE(f->undetermined.empty()) << fmt::format("vehicle {}: {}", vehicle, fmt::join(f->undetermined, ", "));
    EXPECT_EQ(f->interference_source, "current");
    EXPECT_EQ(f->samples_used, fa->samples_used + fb->samples_used);
    const std::vector<double> truth = a.truth.params();
    ASSERT_EQ(f->params.size(), truth.size());
    for (std::size_t i = 0; i < truth.size(); ++i) {
      ASSERT_GT(f->sigma[i], 0) << f->param_names[i];
      const double z = (f->params[i] - truth[i]) / f->sigma[i];
      if (std::getenv("FLIGHT_DEBUG"))
        fmt::print("vehicle {} {} {:.5f} truth {:.5f} sigma {:.5f} (alone {:.5f} {:.5f}) z {:.2f}\n", vehicle, f->param_names[i], f->params[i],
                   truth[i], f->sigma[i], fa->sigma[i], fb->sigma[i], z);
      ss += z * z, ++n, max_abs = std::max(max_abs, std::abs(z));
      beyond3 += std::abs(z) > 3;
      // A term either flight determined alone is known better from both. Not the offsets that
      // trade against a term that flight held (b_z against s_zz, b against k): their σ alone is
      // conditional on the held value, whose error goes into them as bias instead.
      for (const FlightMagResult* alone : {&*fa, &*fb}) {
        const std::string& name = f->param_names[i];
        const bool traded = (name == "b_z" && has(alone->undetermined, "s_zz")) || (name[0] == 'b' && has(alone->undetermined, "k_z"));
        if (alone->sigma[i] > 0 && !traded) ++compared, smaller += f->sigma[i] < alone->sigma[i];
      }
    }
  }
  const double rms = std::sqrt(ss / n);
  fmt::print("combined pulls over 20 vehicles: {} parameters, rms {:.2f}, max |z| {:.2f}, {} beyond 3 sigma; sigma smaller than alone "
             "in {} of {}\n", n, rms, max_abs, beyond3, smaller, compared);
  EXPECT_LE(beyond3, n / 100);
  EXPECT_LT(max_abs, 4.0);
  EXPECT_GT(rms, 0.6);
  EXPECT_LT(rms, 1.5);
  EXPECT_EQ(smaller, compared);
  EXPECT_GT(compared, 20 * 12);  // most terms each flight determined alone were compared
}

// Amperes and throttle are different units: a pool where one flight logs no current follows
// the throttle of all (every flight logs it).
TEST(FlightCombine, MixedCurrentAndThrottleFollowTheThrottle) {
  sim::FlightSpec s1 = level(77, 1), s2 = level(77, 2);
  s2.interference = "throttle";
  const sim::FlightRecording a = sim::simulate_flight(s1), b = sim::simulate_flight(s2);
  ASSERT_FALSE(a.current.empty());
  ASSERT_TRUE(b.current.empty());
  const std::vector<FlightMagInput> in = {input_of(a), input_of(b)};
  auto f = calibrate_mag_flights(in, std::vector<double>{0.05, 0.05});
  ASSERT_TRUE(f) << f.error().message;
  EXPECT_EQ(f->interference_source, "throttle");
}

TEST(FlightCombine, RefusesALagMissingAndAFlightWithoutAttitude) {
  const sim::FlightRecording a = sim::simulate_flight(level(78, 1));
  std::vector<FlightMagInput> in = {input_of(a), input_of(a)};
  EXPECT_FALSE(calibrate_mag_flights(in, std::vector<double>{0.05}));
  in[1].attitude = {};
  auto f = calibrate_mag_flights(in, std::vector<double>{0.05, 0.05});
  ASSERT_FALSE(f);
  EXPECT_NE(f.error().message.find("flight 2"), std::string::npos) << f.error().message;
}

// Two level flights leave s_zz undetermined together too: it stays at the first log's own
// calibration (not at zero), and the warning says so.
TEST(FlightCombine, HeldTermsStayAtTheFirstLogsCalibration) {
  const sim::FlightRecording a = sim::simulate_flight(level(611, 3));
  const sim::FlightRecording b = sim::simulate_flight(level(611, 4));
  Affine logged;
  logged.M = Mat3::Identity();
  logged.M(2, 2) = 1.04, logged.M(0, 1) = logged.M(1, 0) = 0.01;
  logged.b = Vec3(0.02, -0.01, 0.03);
  std::vector<FlightMagInput> in = {input_of(a), input_of(b)};
  in[0].log_calibration = logged;
  auto fa = calibrate_mag_flight(in[0]);
  auto fb = calibrate_mag_flight(in[1]);
  ASSERT_TRUE(fa && fb);
  const std::vector<double> lags = {fa->lag_s, fb->lag_s};
  auto f = calibrate_mag_flights(in, lags);
  ASSERT_TRUE(f) << f.error().message;
  ASSERT_TRUE(has(f->undetermined, "s_zz")) << fmt::format("{}", fmt::join(f->determined, ", "));
  const std::size_t zz = static_cast<std::size_t>(std::find(f->param_names.begin(), f->param_names.end(), "s_zz") - f->param_names.begin());
  EXPECT_NEAR(f->params[zz], 0.04, 1e-12);
  EXPECT_TRUE(f->held_at_log);
  EXPECT_NE(fmt::format("{}", fmt::join(f->warnings, "; ")).find("first log's own calibration"), std::string::npos);
  // Without a calibration in the first log: identity, and said.
  std::swap(in[0], in[1]);
  auto g = calibrate_mag_flights(in, std::vector<double>{fb->lag_s, fa->lag_s});
  ASSERT_TRUE(g);
  ASSERT_TRUE(has(g->undetermined, "s_zz"));
  EXPECT_EQ(g->params[zz], 0.0);
  EXPECT_FALSE(g->held_at_log);
}
