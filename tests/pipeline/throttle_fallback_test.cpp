// The throttle from the motor outputs when the log has no CTUN (ArduPilot RCOU) or no
// actuator_motors (PX4 actuator_outputs): imucal-sim's flight with the interference following
// the throttle, logged only as PWM; the flight fit agrees with the same flight's fit from the
// usual throttle and recovers the truth, and the reader says where the throttle came from and
// over which PWM range.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>

#include "flight_log.hpp"
#include "imucal/gps_time.hpp"
#include "imucal/pipeline.hpp"

using namespace imucal;

namespace {

std::string write_flight(const std::string& name, const sim::FlightSpec& s0, sim::FlightRecording* rec) {
  const sim::FlightPlace place;
  auto f = expected_field(GeoPosition{place.lat_deg, place.lon_deg, place.alt_m, year_from_utc_us(place.utc_us), "sim"});
  EXPECT_TRUE(f);
  sim::FlightSpec s = s0;
  s.field_ned_gauss = Vec3(f->X_nT, f->Y_nT, f->Z_nT) * 1e-5;
  *rec = sim::simulate_flight(s);
  const std::string path = std::string(IMUCAL_TEST_TMP) + "/" + name;
  std::ofstream(path, std::ios::binary) << (name.ends_with(".ulg") ? sim::flight_ulog(*rec, place) : sim::flight_dataflash(*rec, place));
  return path;
}

SensorResult flight_fit(const std::string& path, InputResult* all) {
  PipelineOptions o;
  o.sensors = {SensorKind::kMag};
  o.mag_method = "flight";
  auto r = calibrate_input(Registry::with_builtins(), path, o);
  EXPECT_TRUE(r) << r.error().message;
  if (!r || r->calibrations.size() != 1) {
    ADD_FAILURE() << (r && !r->failures.empty() ? r->failures[0].error.message : "no calibration");
    return {};
  }
  *all = *r;
  return r->calibrations[0];
}

// The same flight with its throttle logged the usual way (CTUN ThO, actuator_motors) and only as
// the motors' PWM: the same fit (the PWM is the throttle to 1/800, its integer step), and the
// truth within 4σ (two seeds; the pulls over many seeds are in tests/fit).
void check(const std::string& name, const std::string& log, const std::string& said) {
  for (std::uint32_t seed : {31u, 32u}) {
    sim::FlightSpec s;
    s.seed = seed;
    s.interference = "throttle";
    sim::FlightRecording rec;
    InputResult usual_all, pwm_all;
    const SensorResult usual = flight_fit(write_flight("usual_" + name, s, &rec), &usual_all);
    s.throttle_log = log;
    const SensorResult m = flight_fit(write_flight(name, s, &rec), &pwm_all);
    ASSERT_TRUE(m.flight && usual.flight);
    EXPECT_EQ(m.flight->interference_source, "throttle");
    const std::vector<double> truth = rec.truth.params();
    const Calibration& c = m.calibration;
    ASSERT_EQ(c.params.size(), truth.size());
    ASSERT_EQ(usual.calibration.params.size(), truth.size());
    for (std::size_t i = 0; i < truth.size(); ++i) {
      if (c.sigma[i] == 0) continue;  // held
      EXPECT_LT(std::abs(c.params[i] - truth[i]), 4 * c.sigma[i]) << log << " seed " << seed << " " << c.param_names[i];
      EXPECT_LT(std::abs(c.params[i] - usual.calibration.params[i]), 0.3 * c.sigma[i]) << log << " seed " << seed << " " << c.param_names[i];
    }
    for (const char* k : {"k_x", "k_y", "k_z"}) EXPECT_TRUE(std::find(m.flight->determined.begin(), m.flight->determined.end(), k) != m.flight->determined.end()) << k;
    const auto& w = pwm_all.warnings;
    EXPECT_TRUE(std::any_of(w.begin(), w.end(), [&](const std::string& x) { return x.find(said) != std::string::npos; })) << log << ": no warning saying " << said;
    EXPECT_FALSE(std::any_of(usual_all.warnings.begin(), usual_all.warnings.end(), [&](const std::string& x) { return x.find("throttle from") != std::string::npos; }));
  }
}

}  // namespace

TEST(ThrottleFallback, ArduPilotRcouWithoutCtun) { check("flight_rcou.bin", "RCOU", "throttle from RCOU (no CTUN throttle logged): the mean of channels 1,2,3,4 (SERVOn_FUNCTION motors), PWM 1100..1900 us from MOT_PWM_MIN/MAX"); }

TEST(ThrottleFallback, Px4ActuatorOutputsWithoutActuatorMotors) {
  check("flight_outputs.ulg", "actuator_outputs", "throttle from actuator_outputs (no actuator_motors or actuator_controls_0): outputs 1,2,3,4 (PWM_MAIN_FUNCn motors), PWM 1100..1900 us (PWM_MAIN_MIN1/MAX1)");
}
