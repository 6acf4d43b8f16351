// calibrate_combined (imucal-batch --combine) end to end: imucal-sim flights of one vehicle
// written as DataFlash and ULog, read back, the compasses matched by device id, each log's data
// pooled; a log of another vehicle, or one missing a compass, refused naming the file.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>

#include "flight_log.hpp"
#include "imucal/gps_time.hpp"
#include "imucal/pipeline.hpp"

using namespace imucal;

namespace {

std::string write_flight(const std::string& name, sim::FlightSpec s, sim::FlightRecording* rec = nullptr, sim::FlightPlace place = {}) {
  auto f = expected_field(GeoPosition{place.lat_deg, place.lon_deg, place.alt_m, year_from_utc_us(place.utc_us), "sim"});
  EXPECT_TRUE(f);
  s.field_ned_gauss = Vec3(f->X_nT, f->Y_nT, f->Z_nT) * 1e-5;
  const sim::FlightRecording r = sim::simulate_flight(s);
  if (rec) *rec = r;
  const std::string path = std::string(IMUCAL_TEST_TMP) + "/" + name;
  std::ofstream(path, std::ios::binary) << (name.ends_with(".ulg") ? sim::flight_ulog(r, place) : sim::flight_dataflash(r, place));
  return path;
}

sim::FlightSpec level(std::uint32_t vehicle, std::uint32_t seed) {
  sim::FlightSpec s;
  s.vehicle_seed = vehicle, s.seed = seed, s.duration_s = 240;
  return s;
}

sim::FlightSpec banked_steady(std::uint32_t vehicle, std::uint32_t seed) {
  sim::FlightSpec s = level(vehicle, seed);
  s.bank_deg = 35, s.pitch_deg = 12, s.load_swing = 0;
  return s;
}

PipelineOptions mag_flight() {
  PipelineOptions o;
  o.sensors = {SensorKind::kMag};
  return o;
}

bool has(const std::vector<std::string>& v, const std::string& x) { return std::find(v.begin(), v.end(), x) != v.end(); }

}  // namespace

// Two flights of one vehicle at two places and dates (each its own WMM vector): the level one
// leaves s_zz undetermined, the steady banked one the interference; together: everything, the
// truth within 3σ, and every input named.
TEST(CombineInputs, PoolsTwoFlightsOfOneVehicleIntoOneDeterminedFit) {
  sim::FlightRecording ra, rb;
  sim::FlightPlace far;
  far.lat_deg = 47.4, far.lon_deg = 8.5, far.alt_m = 450, far.utc_us = 1609459200LL * 1000000;  // Zurich, 2021
  const std::string a = write_flight("combine_level.bin", level(901, 3), &ra);
  const std::string b = write_flight("combine_banked.bin", banked_steady(901, 4), &rb, far);
  ASSERT_EQ(ra.truth.params(), rb.truth.params());
  const Registry reg = Registry::with_builtins();
  auto r = calibrate_combined(reg, {a, b}, mag_flight());
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->combined_inputs, (std::vector<std::string>{a, b}));
  ASSERT_EQ(r->calibrations.size(), 1u);
  const SensorResult& m = r->calibrations[0];
  ASSERT_TRUE(m.flight);
  EXPECT_TRUE(m.flight->undetermined.empty());
  ASSERT_EQ(m.flight->inputs.size(), 2u);
  EXPECT_EQ(m.flight->inputs[0].input, a);
  EXPECT_EQ(m.flight->inputs[1].input, b);
  EXPECT_EQ(m.flight->inputs[0].device_id, 97539u);
  EXPECT_TRUE(has(m.flight->inputs[0].determined_alone, "b_x") && !has(m.flight->inputs[0].determined_alone, "s_zz"));
  EXPECT_FALSE(has(m.flight->inputs[1].determined_alone, "k_z"));
  // Each log's own field vector: the two places differ by far more than their noise.
  EXPECT_GT((m.flight->inputs[0].field_ned_gauss - m.flight->inputs[1].field_ned_gauss).norm(), 0.3);
  EXPECT_EQ(m.flight->inputs[0].field_model, "wmm2015v2");
  EXPECT_EQ(m.flight->inputs[1].field_model, "wmm2020");
  for (std::size_t k = 0; k < 2; ++k) EXPECT_NEAR(m.flight->inputs[k].lag_s, ra.truth.lag_s, 0.01);
  const std::vector<double> truth = ra.truth.params();
  ASSERT_EQ(m.calibration.params.size(), truth.size());
  for (std::size_t i = 0; i < truth.size(); ++i) {
    ASSERT_GT(m.calibration.sigma[i], 0) << m.calibration.param_names[i];
    EXPECT_LT(std::abs(m.calibration.params[i] - truth[i]), 3 * m.calibration.sigma[i])
        << m.calibration.param_names[i] << " " << m.calibration.params[i] << " truth " << truth[i];
  }
  const std::string text = m.brief();
  EXPECT_NE(text.find("from " + b), std::string::npos) << text;
  EXPECT_NE(text.find("undetermined"), std::string::npos) << text;
  EXPECT_NE(text.find("alone it leaves"), std::string::npos) << text;
}

// The same instance with another device id: another vehicle's compass (or a replaced one):
// refused, naming the file and both ids.
TEST(CombineInputs, RefusesAnotherVehiclesCompassNamingTheFile) {
  sim::FlightSpec other = banked_steady(902, 6);
  other.mag_device_id = 123457;
  const std::string a = write_flight("combine_v1.bin", level(902, 5));
  const std::string b = write_flight("combine_v2.bin", other);
  auto r = calibrate_combined(Registry::with_builtins(), {a, b}, mag_flight());
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find(b), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("device id 97539"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("123457"), std::string::npos) << r.error().message;
}

TEST(CombineInputs, RefusesALogMissingACompassAndAPx4LogBesideAnArduPilotOne) {
  sim::FlightSpec two = level(903, 7);
  two.compasses = 2;
  const std::string a = write_flight("combine_two.bin", two);
  const std::string b = write_flight("combine_one.bin", level(903, 8));
  auto r = calibrate_combined(Registry::with_builtins(), {a, b}, mag_flight());
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find(b), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("same compasses"), std::string::npos) << r.error().message;
  const std::string u = write_flight("combine_px4.ulg", level(903, 9));
  auto p = calibrate_combined(Registry::with_builtins(), {b, u}, mag_flight());
  ASSERT_FALSE(p);
  EXPECT_NE(p.error().message.find("not the same vehicle"), std::string::npos) << p.error().message;
}

TEST(CombineInputs, RefusesOneInputTheAccelerometerAndTheSphereMethod) {
  const std::string a = write_flight("combine_only.bin", level(904, 1));
  const Registry reg = Registry::with_builtins();
  auto one = calibrate_combined(reg, {a}, mag_flight());
  ASSERT_FALSE(one);
  EXPECT_NE(one.error().message.find("two or more"), std::string::npos);
  PipelineOptions acc = mag_flight();
  acc.sensors = {SensorKind::kAccel, SensorKind::kMag};
  auto r = calibrate_combined(reg, {a, a}, acc);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("accel"), std::string::npos) << r.error().message;
  PipelineOptions sphere = mag_flight();
  sphere.mag_method = "sphere";
  auto s = calibrate_combined(reg, {a, a}, sphere);
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("--method sphere"), std::string::npos) << s.error().message;
}

// PX4 logs: the compass matched by CAL_MAG0_ID/sensor_mag's device_id; the pool determines what
// neither flight did alone.
TEST(CombineInputs, Px4FlightsCombineToo) {
  sim::FlightRecording ra;
  const std::string a = write_flight("combine_px4_level.ulg", level(905, 1), &ra);
  const std::string b = write_flight("combine_px4_banked.ulg", banked_steady(905, 2));
  auto r = calibrate_combined(Registry::with_builtins(), {a, b}, mag_flight());
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_EQ(r->calibrations.size(), 1u);
  const SensorResult& m = r->calibrations[0];
  ASSERT_TRUE(m.flight);
  EXPECT_TRUE(m.flight->undetermined.empty());
  EXPECT_EQ(m.flight->inputs[1].device_id, 396809u);
  ASSERT_TRUE(m.device);
  EXPECT_EQ(m.device->device_id, 396809u);
}

// One fit is made in the compass's own axes: logs whose firmware turns the compass differently
// (CAL_MAG0_ROT changed between flights) are refused, naming both rotations.
TEST(CombineInputs, LogsOfDifferentMountingsAreRefused) {
  sim::FlightSpec a = banked_steady(903, 5), b = banked_steady(903, 6);
  a.px4_mag_rot = 0, b.px4_mag_rot = 2;
  const std::string pa = write_flight("combine_rot0.ulg", a), pb = write_flight("combine_rot2.ulg", b);
  auto r = calibrate_combined(Registry::with_builtins(), {pa, pb}, mag_flight());
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("turns this compass otherwise"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("CAL_MAG0_ROT = 2"), std::string::npos) << r.error().message;
}
