// Stage fit's flight method end to end: imucal-sim's flight written as a DataFlash log (ATT,
// BAT, MAG, GPS), read back, the WMM vector of its GPS place and date, and auto picking the
// flight fit because the samples cover only part of the sphere; the truth within 3σ.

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
  std::ofstream(path, std::ios::binary) << sim::flight_dataflash(*rec, place);
  return path;
}

}  // namespace

TEST(FlightStage, AutoPicksTheFlightFitAndRecoversTheTruth) {
  sim::FlightSpec s;
  s.seed = 7;
  sim::FlightRecording rec;
  const std::string path = write_flight("flight_level.bin", s, &rec);
  Registry reg = Registry::with_builtins();
  PipelineOptions o;
  o.sensors = {SensorKind::kMag};
  auto r = calibrate_input(reg, path, o);
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_EQ(r->calibrations.size(), 1u) << (r->failures.empty() ? "" : r->failures[0].error.message);
  const SensorResult& m = r->calibrations[0];
  EXPECT_EQ(m.method, "flight");
  EXPECT_NE(m.method_reason.find("only part of the sphere"), std::string::npos) << m.method_reason;
  ASSERT_TRUE(m.flight);
  EXPECT_EQ(m.flight->undetermined, std::vector<std::string>{"s_zz"});
  EXPECT_EQ(m.flight->interference_source, "current");
  EXPECT_NEAR(m.flight->lag_s, rec.truth.lag_s, 0.01);
  const std::vector<double> truth = rec.truth.params();
  const Calibration& c = m.calibration;
  ASSERT_EQ(c.params.size(), truth.size());
  for (std::size_t i = 0; i < truth.size(); ++i) {
    if (c.sigma[i] == 0) continue;  // held
    EXPECT_LT(std::abs(c.params[i] - truth[i]), 3 * c.sigma[i]) << c.param_names[i] << " " << c.params[i] << " truth " << truth[i];
  }
}

TEST(FlightStage, MethodSphereKeepsTheRefusal) {
  sim::FlightSpec s;
  s.duration_s = 120;
  sim::FlightRecording rec;
  const std::string path = write_flight("flight_sphere.bin", s, &rec);
  Registry reg = Registry::with_builtins();
  PipelineOptions o;
  o.sensors = {SensorKind::kMag};
  o.mag_method = "sphere";
  auto r = calibrate_input(reg, path, o);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_TRUE(r->calibrations.empty());
  ASSERT_EQ(r->failures.size(), 1u);
  EXPECT_NE(r->failures[0].error.message.find("cover only part of the sphere"), std::string::npos);
}
