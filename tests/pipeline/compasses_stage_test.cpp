// Stage compasses end to end on imucal-sim's flights with three compasses, the second mounted
// turned by a known ArduPilot rotation while the log keeps COMPASS_ORIENT2 = 0: over seeds and
// rotations the wrong one is found and the right COMPASS_ORIENT2 suggested, the others trusted;
// and the heading change against the log's yaw equals the one the true calibration gives
// (computed here with the textbook tilt compensation from the log's Euler angles).

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "flight_log.hpp"
#include "imucal/compass_check.hpp"
#include "imucal/gps_time.hpp"
#include "imucal/pipeline.hpp"

using namespace imucal;

namespace {

constexpr double kDeg = M_PI / 180;

std::string write_flight(const std::string& name, sim::FlightSpec s, sim::FlightRecording* rec) {
  const sim::FlightPlace place;
  auto f = expected_field(GeoPosition{place.lat_deg, place.lon_deg, place.alt_m, year_from_utc_us(place.utc_us), "sim"});
  EXPECT_TRUE(f);
  s.field_ned_gauss = Vec3(f->X_nT, f->Y_nT, f->Z_nT) * 1e-5;
  *rec = sim::simulate_flight(s);
  const std::string path = std::string(IMUCAL_TEST_TMP) + "/" + name;
  std::ofstream(path, std::ios::binary) << sim::flight_dataflash(*rec, place);
  return path;
}

Expected<InputResult> run(const std::string& path) {
  static const Registry reg = Registry::with_builtins();
  PipelineOptions o;
  o.sensors = {SensorKind::kMag};
  return calibrate_input(reg, path, o);
}

// Heading error of one field against the logged roll, pitch, yaw (degrees), tilt-compensated the
// textbook way: Xh = mx cosθ + my sinφ sinθ + mz cosφ sinθ, Yh = my cosφ − mz sinφ.
double heading_error_deg(const Vec3& m, double roll_deg, double pitch_deg, double yaw_deg, double decl_deg) {
  const double p = roll_deg * kDeg, t = pitch_deg * kDeg;
  const double xh = m.x() * std::cos(t) + m.y() * std::sin(p) * std::sin(t) + m.z() * std::cos(p) * std::sin(t);
  const double yh = m.y() * std::cos(p) - m.z() * std::sin(p);
  return std::remainder(std::atan2(-yh, xh) / kDeg + decl_deg - yaw_deg, 360.0);
}

}  // namespace

TEST(CompassesStage, FindsTheRotatedCompassOverSeedsAndRotations) {
  // A few seeds and rotations here (each is a whole run); every rotation is searched on
  // synthetic compasses in judge/compass_check_test.cpp.
  const int rotations[] = {2, 8, 14, 24, 1, 37};
  int n = 0;
  for (int k = 0; k < 6; ++k) {
    sim::FlightSpec s;
    s.duration_s = 120;
    s.seed = 100 + static_cast<unsigned>(k);
    s.compasses = 3;
    s.second_rotation_id = rotations[k];
    sim::FlightRecording rec;
    const std::string path = write_flight("compasses_" + std::to_string(k) + ".bin", s, &rec);
    auto r = run(path);
    ASSERT_TRUE(r) << r.error().message;
    ASSERT_TRUE(r->compasses) << "seed " << s.seed;
    const CompassReport& c = *r->compasses;
    EXPECT_EQ(c.reference, "wmm");
    ASSERT_EQ(c.rotations.size(), 3u);
    ASSERT_EQ(c.pairs.size(), 3u);
    for (int i = 0; i < 3; ++i) {
      const RotationCheck& rc = c.rotations[static_cast<std::size_t>(i)];
      if (i == 1) {
        EXPECT_TRUE(rc.wrong) << "rotation " << rotations[k] << " seed " << s.seed;
        ASSERT_TRUE(rc.suggested_orient_id) << rc.suggestion;
        EXPECT_EQ(*rc.suggested_orient_id, rotations[k]) << rc.suggestion;
        EXPECT_NE(rc.suggestion.find("COMPASS_ORIENT2 = " + std::to_string(rotations[k])), std::string::npos) << rc.suggestion;
        EXPECT_FALSE(c.ranking[1].trusted);
        EXPECT_EQ(c.ranking[1].priority, 0);
      } else {
        EXPECT_FALSE(rc.wrong) << "mag" << i << " seed " << s.seed << ": " << rc.suggestion;
        EXPECT_TRUE(c.ranking[static_cast<std::size_t>(i)].trusted) << c.ranking[static_cast<std::size_t>(i)].why;
        EXPECT_GE(c.ranking[static_cast<std::size_t>(i)].priority, 1);
      }
    }
    // The two correctly mounted compasses agree with each other under ArduPilot's limits.
    EXPECT_TRUE(c.pairs[1].a.instance == 0 && c.pairs[1].b.instance == 2);
    EXPECT_TRUE(c.pairs[1].consistent);
    ++n;
  }
  EXPECT_EQ(n, 6);
}

TEST(CompassesStage, HeadingChangeEqualsTheTruths) {
  for (unsigned seed : {3u, 11u, 29u}) {
    sim::FlightSpec s;
    s.duration_s = 180;
    s.seed = seed;
    sim::FlightRecording rec;
    const std::string path = write_flight("heading_" + std::to_string(seed) + ".bin", s, &rec);
    auto r = run(path);
    ASSERT_TRUE(r) << r.error().message;
    ASSERT_EQ(r->calibrations.size(), 1u);
    const SensorResult& m = r->calibrations[0];
    ASSERT_TRUE(m.heading);
    // The truth: the log's samples (raw, the sim applied no calibration) with and without the
    // true calibration, against the logged attitude at the true lag (nearest attitude sample).
    const double decl = std::atan2(rec.field_ned_gauss.y(), rec.field_ned_gauss.x()) / kDeg;
    const Mat3 M = Mat3::Identity() + rec.truth.S;
    double sb = 0, sa = 0, qb = 0, qa = 0;
    std::size_t n = 0;
    for (const Sample& x : rec.mag) {
      const double t = static_cast<double>(x.t_us) * 1e-6 - rec.truth.lag_s;
      const auto i = static_cast<std::size_t>(std::floor(t * s.att_hz));
      if (t < 0 || i + 1 >= rec.yaw_deg.size()) continue;
      const double f = t * s.att_hz - static_cast<double>(i);  // linear between the logged ATT samples, yaw across 360
      auto lerp = [&](const std::vector<double>& v, bool wrap) {
        const double d = wrap ? std::remainder(v[i + 1] - v[i], 360.0) : v[i + 1] - v[i];
        return v[i] + f * d;
      };
      const double roll = lerp(rec.roll_deg, false), pitch = lerp(rec.pitch_deg, false), yaw = lerp(rec.yaw_deg, true);
      const double cur = rec.current[std::min(rec.current.size() - 1, static_cast<std::size_t>(std::llround(t * s.current_hz)))].current_a;
      const Vec3 raw = x.value.unaryExpr([](double v) { return std::round(v * 1000) / 1000; });  // whole mG, as logged
      const Vec3 cal = M * (raw + rec.truth.b_gauss) + rec.truth.k_gauss_per_unit * cur;
      const double eb = heading_error_deg(raw, roll, pitch, yaw, decl);
      const double ea = heading_error_deg(cal, roll, pitch, yaw, decl);
      sb += eb, qb += eb * eb, sa += ea, qa += ea * ea, ++n;
    }
    const double mean_b = sb / n, rms_b = std::sqrt(qb / n), rms_a = std::sqrt(qa / n);
    EXPECT_EQ(m.heading->before_source, "log");  // the sim logs COMPASS_OFS* = 0: the log's calibration is none
    EXPECT_NEAR(m.heading->before.mean_deg, mean_b, 0.2 + 0.02 * std::abs(mean_b)) << "seed " << seed;
    EXPECT_NEAR(m.heading->before.rms_deg, rms_b, 0.2 + 0.02 * rms_b) << "seed " << seed;
    EXPECT_NEAR(m.heading->after.rms_deg, rms_a, 0.3) << "seed " << seed;
    EXPECT_NEAR(m.heading->before.rms_deg - m.heading->after.rms_deg, rms_b - rms_a, 0.3 + 0.02 * rms_b) << "seed " << seed;
    EXPECT_LT(m.heading->after.rms_deg, m.heading->before.rms_deg);
  }
}
