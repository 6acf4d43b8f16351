// Exporting a flight fit's interference: the parameter files put through each firmware's own
// correction with its motor/power compensation (written here from docs/models.md and the
// firmwares' parameter references, not from the exporters) give imucal's calibrated field
// M·(raw + b) + k·u for raw readings at several currents or throttles.
#include <gtest/gtest.h>

#include <random>

#include "imucal/imucal.hpp"

namespace imucal {
namespace {

// A flight fit of compass `instance`: symmetric soft iron, offsets, interference k per unit of
// `source` ("current": gauss/A, "throttle": gauss at full throttle), random but reproducible.
SensorResult flight_result(int instance, const std::string& source, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  SensorResult s;
  Calibration& c = s.calibration;
  c.sensor = SensorId{SensorKind::kMag, instance};
  c.model = "flight_vector";
  c.raw_unit = c.calibrated_unit = "gauss";
  Mat3 S;
  S << 0.05 * u(rng), 0.02 * u(rng), 0.02 * u(rng), 0, 0.05 * u(rng), 0.02 * u(rng), 0, 0, 0.05 * u(rng);
  S(1, 0) = S(0, 1), S(2, 0) = S(0, 2), S(2, 1) = S(1, 2);
  c.affine.M = Mat3::Identity() + S;
  c.affine.b = Vec3(0.2 * u(rng), 0.2 * u(rng), 0.2 * u(rng));
  s.target = Target{0.5, "gauss", "WMM2015", 0};
  s.method = "flight";
  FlightReport& f = s.flight.emplace();
  f.interference_source = source;
  const double per = source == "throttle" ? 0.08 : 0.002;  // about the same field at a 40 A vehicle's load
  f.per_unit = per * Vec3(u(rng), u(rng), u(rng));
  f.determined = {"b_x", "b_y", "b_z", "s_xx", "s_yy", "s_zz", "s_xy", "s_xz", "s_yz", "k_x", "k_y", "k_z"};
  return s;
}

InputResult with(std::vector<SensorResult> cals) {
  InputResult r;
  r.imucal_version = "test";
  r.input = "flight";
  r.calibrations = std::move(cals);
  return r;
}

ParamSet exported(const InputResult& r, const std::string& firmware) {
  const Registry reg = Registry::with_builtins();
  auto text = (*reg.exporter(firmware))->render(r, {});
  EXPECT_TRUE(text) << text.error().message;
  auto p = parse_param_text(text ? *text : "", firmware);
  EXPECT_TRUE(p);
  return p ? *p : ParamSet{};
}

Vec3 imucal_field(const SensorResult& s, const Vec3& raw, double u) { return s.calibration.affine.apply(raw) + s.flight->per_unit * u; }

// ArduPilot (AP_Compass_Backend::correct_field): m = M·(s·(r + OFS)) + MOT·u in mGauss,
// u = throttle 0..1 (MOTCT 1) or battery current in A (MOTCT 2).
Vec3 ardupilot_field_gauss(const ParamSet& p, const std::string& n, const Vec3& raw_g, double throttle, double current_a) {
  auto at = [&](const std::string& k) { return p.at(k); };
  Mat3 M;
  M << at("COMPASS_DIA" + n + "_X"), at("COMPASS_ODI" + n + "_X"), at("COMPASS_ODI" + n + "_Y"), at("COMPASS_ODI" + n + "_X"),
      at("COMPASS_DIA" + n + "_Y"), at("COMPASS_ODI" + n + "_Z"), at("COMPASS_ODI" + n + "_Y"), at("COMPASS_ODI" + n + "_Z"),
      at("COMPASS_DIA" + n + "_Z");
  double s = at("COMPASS_SCALE" + n);
  if (!(s >= 1 / 1.5 && s <= 1.5)) s = 1;
  const Vec3 ofs(at("COMPASS_OFS" + n + "_X"), at("COMPASS_OFS" + n + "_Y"), at("COMPASS_OFS" + n + "_Z"));
  const Vec3 mot(at("COMPASS_MOT" + n + "_X"), at("COMPASS_MOT" + n + "_Y"), at("COMPASS_MOT" + n + "_Z"));
  const int ct = static_cast<int>(at("COMPASS_MOTCT"));
  const double u = ct == 1 ? throttle : ct == 2 ? current_a : 0.0;
  return (M * (s * (raw_g * 1000 + ofs)) + mot * u) / 1000;
}

// PX4 (CAL_MAGn_*, docs/models.md): m = S·(raw + p·c − off), p the throttle 0..1
// (CAL_MAG_COMP_TYP 1, c in G) or battery 0's current in kA (2, c in G/kA).
Vec3 px4_field(const ParamSet& p, int n, const Vec3& raw, double throttle, double current_a) {
  const std::string pre = "CAL_MAG" + std::to_string(n) + "_";
  auto at = [&](const std::string& k) { return p.at(pre + k); };
  Mat3 S;
  S << at("XSCALE"), at("XODIAG"), at("YODIAG"), at("XODIAG"), at("YSCALE"), at("ZODIAG"), at("YODIAG"), at("ZODIAG"), at("ZSCALE");
  const Vec3 off(at("XOFF"), at("YOFF"), at("ZOFF"));
  const Vec3 c(at("XCOMP"), at("YCOMP"), at("ZCOMP"));
  const int typ = static_cast<int>(p.at("CAL_MAG_COMP_TYP"));
  const double power = typ == 1 ? throttle : typ == 2 ? current_a / 1000.0 : 0.0;
  return S * (raw + power * c - off);
}

void expect_close(const Vec3& a, const Vec3& b, const std::string& what) {
  EXPECT_LT((a - b).norm(), 1e-6) << what << ": " << a.transpose() << " vs " << b.transpose();
}

const Vec3 kRaw[] = {Vec3(0.3, -0.1, 0.2), Vec3(-0.1, 0.45, 0.05), Vec3(0.2, 0.2, -0.3)};

TEST(InterferenceExport, ArduPilotMotPerAmpereAndAtFullThrottle) {
  for (const std::string source : {"current", "throttle"}) {
    for (std::uint32_t seed = 1; seed <= 5; ++seed) {
      const SensorResult s = flight_result(1, source, seed);
      const ParamSet p = exported(with({s}), "ardupilot");
      ASSERT_TRUE(p.count("COMPASS_MOTCT")) << source;
      EXPECT_EQ(p.at("COMPASS_MOTCT"), source == "throttle" ? 1 : 2);
      ASSERT_TRUE(p.count("COMPASS_MOT2_X"));
      for (const Vec3& raw : kRaw)
        for (double u : {0.0, 0.35, 1.0, 25.0}) {
          const double thr = source == "throttle" ? u : 0.5, cur = source == "current" ? u : 10.0;
          expect_close(ardupilot_field_gauss(p, "2", raw, thr, cur), imucal_field(s, raw, u), source + " u=" + std::to_string(u));
        }
    }
  }
}

TEST(InterferenceExport, Px4CompInGaussPerKiloampereAndGauss) {
  for (const std::string source : {"current", "throttle"}) {
    for (std::uint32_t seed = 1; seed <= 5; ++seed) {
      const SensorResult s = flight_result(0, source, seed);
      const ParamSet p = exported(with({s}), "px4");
      ASSERT_TRUE(p.count("CAL_MAG_COMP_TYP")) << source;
      EXPECT_EQ(p.at("CAL_MAG_COMP_TYP"), source == "throttle" ? 1 : 2);
      for (const Vec3& raw : kRaw)
        for (double u : {0.0, 0.35, 1.0, 25.0}) {
          const double thr = source == "throttle" ? u : 0.5, cur = source == "current" ? u : 10.0;
          expect_close(px4_field(p, 0, raw, thr, cur), imucal_field(s, raw, u), source + " u=" + std::to_string(u));
        }
    }
  }
}

// A compass the firmware turns into the body frame (ROTATION_ROLL_90, ROTATION_YAW_45 and a
// board trim): the fit's M, b, k are in the compass's axes. PX4 corrects in those axes and turns
// after (body = R·S·(raw + p·c − off)); ArduPilot turns first and corrects in the body frame
// (body = D·(R·raw + OFS) + MOT·u). Either file through its firmware's formula gives
// R·(M·(raw + b) + k·u).
TEST(InterferenceExport, ARotatedCompassIsWrittenInEachFirmwaresFrame) {
  const Mat3 roll_90 = Eigen::AngleAxisd(M_PI / 2, Vec3::UnitX()).toRotationMatrix();
  const Mat3 yaw_45_trim = Eigen::AngleAxisd(0.03, Vec3::UnitY()).toRotationMatrix() * Eigen::AngleAxisd(M_PI / 4, Vec3::UnitZ()).toRotationMatrix();
  for (const Mat3& R : {roll_90, yaw_45_trim})
    for (const std::string source : {"current", "throttle"}) {
      SensorResult s = flight_result(1, source, 9);
      s.calibration.frame.body_from_raw = R;
      s.calibration.frame.source = "test";
      const ParamSet ap = exported(with({s}), "ardupilot"), px4 = exported(with({s}), "px4");
      for (const Vec3& raw : kRaw)
        for (double u : {0.0, 0.35, 1.0, 25.0}) {
          const double thr = source == "throttle" ? u : 0.5, cur = source == "current" ? u : 10.0;
          const Vec3 want = R * imucal_field(s, raw, u);
          expect_close(ardupilot_field_gauss(ap, "2", R * raw, thr, cur), want, "ardupilot " + source);
          expect_close(R * px4_field(px4, 1, raw, thr, cur), want, "px4 " + source);
        }
    }
}

// A result read back from its JSON (what Python's export and a ground station hold) exports
// the same files: the compass's frame, the interference and what the flight determined survive.
TEST(InterferenceExport, AResultReadBackFromJsonExportsTheSameFiles) {
  SensorResult s = flight_result(1, "current", 11);
  s.calibration.frame.body_from_raw = Eigen::AngleAxisd(M_PI / 2, Vec3::UnitX()).toRotationMatrix();
  s.calibration.frame.source = "ArduPilot AHRS_ORIENTATION = 16 (ROTATION_ROLL_90) (internal compass)";
  const InputResult r = with({s});
  auto back = result_from_json(to_json(r));
  ASSERT_TRUE(back) << back.error().message;
  ASSERT_EQ(back->calibrations.size(), 1u);
  EXPECT_TRUE(back->calibrations[0].calibration.frame.body_from_raw.isApprox(s.calibration.frame.body_from_raw, 1e-15));
  EXPECT_EQ(back->calibrations[0].calibration.frame.source, s.calibration.frame.source);
  const Registry reg = Registry::with_builtins();
  for (const char* fw : {"ardupilot", "px4"}) {
    auto direct = (*reg.exporter(fw))->render(r, {}), again = (*reg.exporter(fw))->render(*back, {});
    ASSERT_TRUE(direct && again) << fw;
    EXPECT_EQ(*direct, *again) << fw;
    EXPECT_TRUE(direct->find(std::string(fw) == "px4" ? "CAL_MAG1_XCOMP" : "COMPASS_MOT2_X") != std::string::npos) << *direct;
  }
}

TEST(InterferenceExport, NoInterferenceWritesNoCompensation) {
  SensorResult s = flight_result(0, "current", 3);
  s.flight->interference_source.clear();
  const ParamSet ap = exported(with({s}), "ardupilot"), px4 = exported(with({s}), "px4");
  EXPECT_FALSE(ap.count("COMPASS_MOTCT"));
  EXPECT_FALSE(ap.count("COMPASS_MOT_X"));
  EXPECT_FALSE(px4.count("CAL_MAG_COMP_TYP"));
  EXPECT_FALSE(px4.count("CAL_MAG0_XCOMP"));
}

// Interference fitted but held (the flight did not determine it): the vehicle's own
// compensation is not overwritten with zeros.
TEST(InterferenceExport, UndeterminedInterferenceIsNotWritten) {
  SensorResult s = flight_result(0, "current", 4);
  s.flight->per_unit.setZero();
  s.flight->determined = {"b_x", "b_y", "b_z"};
  s.flight->undetermined = {"k_x", "k_y", "k_z"};
  const Registry reg = Registry::with_builtins();
  auto ap = (*reg.exporter("ardupilot"))->render(with({s}), {});
  auto px4 = (*reg.exporter("px4"))->render(with({s}), {});
  ASSERT_TRUE(ap && px4);
  EXPECT_EQ(ap->find("COMPASS_MOTCT"), std::string::npos);
  EXPECT_EQ(ap->find("COMPASS_MOT_X,"), std::string::npos);
  EXPECT_NE(ap->find("did not determine the interference"), std::string::npos);
  EXPECT_EQ(px4->find("CAL_MAG_COMP_TYP"), std::string::npos);
  EXPECT_NE(px4->find("did not determine the interference"), std::string::npos);
}

// One COMPASS_MOTCT / CAL_MAG_COMP_TYP per vehicle: compasses fitted against different
// variables are written with the first one's type and a comment on the other.
TEST(InterferenceExport, MixedSourcesSayWhichTypeWasKept) {
  const Registry reg = Registry::with_builtins();
  const InputResult r = with({flight_result(0, "current", 1), flight_result(1, "throttle", 2)});
  auto ap = (*reg.exporter("ardupilot"))->render(r, {});
  ASSERT_TRUE(ap);
  EXPECT_NE(ap->find("COMPASS_MOTCT is already 2"), std::string::npos) << *ap;
  auto px4 = (*reg.exporter("px4"))->render(r, {});
  ASSERT_TRUE(px4);
  EXPECT_NE(px4->find("CAL_MAG_COMP_TYP is already 2"), std::string::npos) << *px4;
}

}  // namespace
}  // namespace imucal
