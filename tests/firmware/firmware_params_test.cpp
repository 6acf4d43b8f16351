// Undoing the autopilot's calibration, tested against independent implementations of each
// firmware's forward formula (docs/models.md, "Undoing the autopilot's calibration"), written here in the firmware's
// own notation.
#include <gtest/gtest.h>

#include <cmath>

#include "imucal/compass_check.hpp"
#include "imucal/imucal.hpp"

namespace imucal {
namespace {

// Rotations written out by hand for the enum values the tests use.
Mat3 yaw90() { return (Mat3() << 0, -1, 0, 1, 0, 0, 0, 0, 1).finished(); }
Mat3 roll180() { return (Mat3() << 1, 0, 0, 0, -1, 0, 0, 0, -1).finished(); }
Mat3 euler_zyx_deg(double r, double p, double y) {
  r *= M_PI / 180, p *= M_PI / 180, y *= M_PI / 180;
  const double cr = std::cos(r), sr = std::sin(r), cp = std::cos(p), sp = std::sin(p), cy = std::cos(y), sy = std::sin(y);
  Mat3 m;
  m << cp * cy, sr * sp * cy - cr * sy, cr * sp * cy + sr * sy,
       cp * sy, sr * sp * sy + cr * cy, cr * sp * sy - sr * cy,
       -sp, sr * cp, cr * cp;
  return m;
}

const Vec3 kRaws[] = {Vec3(0.3, -0.2, -9.7), Vec3(9.9, 0.1, 0.2), Vec3(-0.21, 0.33, 0.41)};

TEST(Decalibrate, Px4AccelerometerInverseMatchesFirmwareFormula) {
  const std::string text =
      "# Onboard parameters for Vehicle 1\n"
      "1\t1\tCAL_ACC0_XOFF\t0.12\t9\n1\t1\tCAL_ACC0_YOFF\t-0.05\t9\n1\t1\tCAL_ACC0_ZOFF\t0.3\t9\n"
      "1\t1\tCAL_ACC0_XSCALE\t1.01\t9\n1\t1\tCAL_ACC0_YSCALE\t0.98\t9\n1\t1\tCAL_ACC0_ZSCALE\t1.02\t9\n"
      "1\t1\tCAL_ACC0_ROT\t-1\t6\n1\t1\tSENS_BOARD_ROT\t2\t6\n1\t1\tSENS_BOARD_X_OFF\t1.5\t9\n"
      "1\t1\tSENS_BOARD_Y_OFF\t-0.7\t9\n1\t1\tSENS_BOARD_Z_OFF\t2.0\t9\n";
  auto p = parse_param_text(text, "px4.params");
  ASSERT_TRUE(p) << p.error().message;
  auto fc = firmware_calibration(*p, {SensorKind::kAccel, 0});
  ASSERT_TRUE(fc) << fc.error().message;
  EXPECT_EQ(fc->firmware, Firmware::kPx4);
  const Vec3 b(0.12, -0.05, 0.3), k(1.01, 0.98, 1.02);
  const Mat3 R = euler_zyx_deg(1.5, -0.7, 2.0) * yaw90();
  for (const Vec3& raw : kRaws) {
    const Vec3 body = R * (raw - b).cwiseProduct(k);  // PX4: a_body = R·((raw − b) ⊙ k)
    EXPECT_LT((fc->to_raw(body) - raw).norm(), 1e-12);
  }
}

TEST(Decalibrate, Px4MagnetometerInverseMatchesFirmwareFormula) {
  const std::string text =
      "CAL_MAG1_XOFF 0.05\nCAL_MAG1_YOFF -0.02\nCAL_MAG1_ZOFF 0.11\nCAL_MAG1_XSCALE 1.05\nCAL_MAG1_YSCALE 0.97\n"
      "CAL_MAG1_ZSCALE 1.01\nCAL_MAG1_XODIAG 0.02\nCAL_MAG1_YODIAG -0.01\nCAL_MAG1_ZODIAG 0.03\nCAL_MAG1_ROT 8\n";
  auto p = parse_param_text(text, "mag.params");
  ASSERT_TRUE(p);
  auto fc = firmware_calibration(*p, {SensorKind::kMag, 1});
  ASSERT_TRUE(fc) << fc.error().message;
  Mat3 S;
  S << 1.05, 0.02, -0.01, 0.02, 0.97, 0.03, -0.01, 0.03, 1.01;
  const Vec3 b(0.05, -0.02, 0.11);
  for (const Vec3& raw : kRaws) {
    const Vec3 body = roll180() * (S * (raw / 20 - b));  // PX4: m = R·S·(raw − b)
    EXPECT_LT((fc->to_raw(body) - raw / 20).norm(), 1e-12);
  }
}

TEST(Decalibrate, ArduPilotAccelerometerInverseMatchesFirmwareFormula) {
  const std::string text =
      "INS_ACC2OFFS_X,0.2\nINS_ACC2OFFS_Y,-0.1\nINS_ACC2OFFS_Z,0.05\nINS_ACC2SCAL_X,1.003\n"
      "INS_ACC2SCAL_Y,0.995\nINS_ACC2SCAL_Z,1.01\nAHRS_ORIENTATION,2\n";
  auto p = parse_param_text(text, "ap.param");
  ASSERT_TRUE(p);
  auto fc = firmware_calibration(*p, {SensorKind::kAccel, 1});
  ASSERT_TRUE(fc) << fc.error().message;
  EXPECT_EQ(fc->firmware, Firmware::kArduPilot);
  for (const Vec3& raw : kRaws) {
    // ArduPilot: a = Rot(AHRS_ORIENTATION)·((raw − INS_ACCOFFS) ⊙ INS_ACCSCAL)
    const Vec3 a = yaw90() * (raw - Vec3(0.2, -0.1, 0.05)).cwiseProduct(Vec3(1.003, 0.995, 1.01));
    EXPECT_LT((fc->to_raw(a) - raw).norm(), 1e-12);
  }
}

TEST(Decalibrate, ArduPilotCompassInverseMatchesFirmwareFormula) {
  const std::string text =
      "COMPASS_OFS_X 120\nCOMPASS_OFS_Y -45\nCOMPASS_OFS_Z 200\nCOMPASS_DIA_X 1.02\nCOMPASS_DIA_Y 0.98\n"
      "COMPASS_DIA_Z 1.01\nCOMPASS_ODI_X 0.01\nCOMPASS_ODI_Y -0.02\nCOMPASS_ODI_Z 0.015\nCOMPASS_SCALE 1.1\n"
      "COMPASS_EXTERNAL 1\nCOMPASS_ORIENT 8\nAHRS_ORIENTATION 2\n";
  auto p = parse_param_text(text, "ap.param");
  ASSERT_TRUE(p);
  auto fc = firmware_calibration(*p, {SensorKind::kMag, 0});
  ASSERT_TRUE(fc) << fc.error().message;
  Mat3 M;
  M << 1.02, 0.01, -0.02, 0.01, 0.98, 0.015, -0.02, 0.015, 1.01;
  const Vec3 ofs(120, -45, 200);
  for (const Vec3& raw_g : kRaws) {
    const Vec3 raw = raw_g / 20;                                      // gauss
    const Vec3 logged_mG = M * (1.1 * (roll180() * (raw * 1000) + ofs));  // m = M·(s·(R·raw + OFS))
    EXPECT_LT((fc->to_raw(logged_mG / 1000) - raw).norm(), 1e-12);
  }
}

TEST(Decalibrate, MissingAndUnknownParametersAreExplained) {
  auto p = parse_param_text("CAL_ACC0_XOFF 0.1\nCAL_ACC0_ROT 77\n", "x");
  ASSERT_TRUE(p);
  auto fc = firmware_calibration(*p, {SensorKind::kAccel, 0});
  ASSERT_FALSE(fc);
  EXPECT_NE(fc.error().message.find("rotation 77"), std::string::npos);
  auto none = firmware_calibration(*p, {SensorKind::kMag, 0});
  ASSERT_FALSE(none);
  EXPECT_NE(none.error().message.find("CAL_MAG0_XOFF"), std::string::npos);
  auto q = parse_param_text("FOO 1\n", "y");
  ASSERT_TRUE(q);
  EXPECT_FALSE(firmware_calibration(*q, {SensorKind::kAccel, 0}));
}

TEST(ParamFile, ReadsAllThreeLayoutsAndRejectsGarbage) {
  auto a = parse_param_text("1\t1\tCAL_ACC0_XOFF\t0.25\t9\n", "a");
  auto b = parse_param_text("CAL_ACC0_XOFF 0.25  # comment\n", "b");
  auto c = parse_param_text("CAL_ACC0_XOFF,0.25\r\n", "c");
  for (const auto* r : {&a, &b, &c}) {
    ASSERT_TRUE(*r) << r->error().message;
    EXPECT_DOUBLE_EQ((**r).at("CAL_ACC0_XOFF"), 0.25);
  }
  auto bad = parse_param_text("CAL_ACC0_XOFF 0.1\nCAL_ACC0_YOFF nan\n", "p.params");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("p.params:2"), std::string::npos) << bad.error().message;
  EXPECT_FALSE(parse_param_text("", "empty"));
}

TEST(ParamFile, DecimalCommasFractionalIntegersAndExtraFieldsAreRefusedWithTheLine) {
  const std::pair<const char*, const char*> cases[] = {
      {"CAL_ACC0_YOFF 0.2\nCAL_ACC0_XOFF,0,1\n", "x.param:2: value \"0,1\" has a decimal comma (write 0.1)"},
      {"1\t1\tCAL_ACC0_XOFF\t0,1\t9\n", "x.param:1: value \"0,1\" has a decimal comma (write 0.1)"},
      {"CAL_ACC0_XOFF 0,1\n", "x.param:1: value \"0,1\" has a decimal comma (write 0.1)"},
      {"1\t1\tCAL_ACC0_ROT\t2.5\t6\n", "x.param:1: value 2.5 is not a whole number, but its type (6) is an integer"},
      {"1\t1\tCAL_ACC0_XOFF\t0.1\t42\n", "x.param:1: type \"42\" is not a MAV_PARAM_TYPE"},
      {"CAL_ACC0_XOFF 0.1 0.2\n", "x.param:1: expected NAME VALUE; got 3 fields"},
      {"CAL_ACC0_XOFF,0.1,abc\n", "x.param:1: expected one value after the name"},
      {"CAL_ACC0_XOFF inf\n", "x.param:1: value \"inf\" is not a finite number"},
  };
  for (const auto& [text, want] : cases) {
    auto p = parse_param_file(text, "x.param");
    ASSERT_FALSE(p) << text;
    EXPECT_NE(p.error().message.find(want), std::string::npos) << p.error().message;
  }
  // A byte order mark (Windows editors) is not part of the first name.
  auto bom = parse_param_text("\xEF\xBB\xBF" "CAL_ACC0_XOFF 0.25\n", "bom");
  ASSERT_TRUE(bom) << bom.error().message;
  EXPECT_DOUBLE_EQ(bom->at("CAL_ACC0_XOFF"), 0.25);
}

const char* kTwoVehicles =
    "# Onboard parameters for two vehicles\n"
    "1\t1\tCAL_ACC0_XOFF\t0.1\t9\n1\t1\tCAL_ACC0_XSCALE\t1.01\t9\n"
    "2\t1\tCAL_ACC0_XOFF\t0.3\t9\n2\t1\tCAL_ACC0_XSCALE\t0.97\t9\n";

TEST(DecalParams, AFileOfSeveralVehiclesNeedsOneChosen) {
  auto f = parse_param_file(kTwoVehicles, "two.params");
  ASSERT_TRUE(f) << f.error().message;
  EXPECT_EQ(f->vehicles, (std::vector<int>{1, 2}));
  auto none = check_decal_params(*f);
  ASSERT_FALSE(none);
  EXPECT_NE(none.error().message.find("two.params holds the parameters of vehicles 1 and 2: choose one with --decal-sysid N"),
            std::string::npos) << none.error().message;
  auto two = check_decal_params(*f, 2);
  ASSERT_TRUE(two) << two.error().message;
  EXPECT_EQ(two->vehicle, 2);
  EXPECT_DOUBLE_EQ(two->params.at("CAL_ACC0_XOFF"), 0.3);  // lines 4 and 5, not the last line of vehicle 1
  EXPECT_DOUBLE_EQ(two->params.at("CAL_ACC0_XSCALE"), 0.97);
  EXPECT_EQ(two->lines.at("CAL_ACC0_XOFF"), 4u);
  auto one = check_decal_params(*f, 1);
  ASSERT_TRUE(one);
  EXPECT_DOUBLE_EQ(one->params.at("CAL_ACC0_XOFF"), 0.1);
  auto three = check_decal_params(*f, 3);
  ASSERT_FALSE(three);
  EXPECT_NE(three.error().message.find("no parameters of vehicle 3 (it holds vehicles 1 and 2)"), std::string::npos)
      << three.error().message;
  auto plain = parse_param_file("CAL_ACC0_XOFF 0.1\n", "plain.param");
  ASSERT_TRUE(plain);
  auto chosen = check_decal_params(*plain, 1);
  ASSERT_FALSE(chosen);
  EXPECT_NE(chosen.error().message.find("names no vehicle"), std::string::npos) << chosen.error().message;
  EXPECT_EQ(check_decal_params(*plain)->vehicle, -1);
}

TEST(DecalParams, RepeatedNamesConflictingAreRefusedIdenticalAreWarned) {
  auto f = parse_param_file("CAL_ACC0_XOFF 0.1\nCAL_ACC0_YOFF 0.2\nCAL_ACC0_XOFF 0.15\n", "dup.param");
  ASSERT_TRUE(f);
  auto d = check_decal_params(*f);
  ASSERT_FALSE(d);
  EXPECT_NE(d.error().message.find("dup.param:3: CAL_ACC0_XOFF = 0.15 contradicts line 1 (0.1)"), std::string::npos)
      << d.error().message;
  auto g = check_decal_params(*parse_param_file("CAL_ACC0_XOFF 0.1\nCAL_ACC0_XOFF 0.1\n", "same.param"));
  ASSERT_TRUE(g) << g.error().message;
  ASSERT_EQ(g->warnings.size(), 1u);
  EXPECT_NE(g->warnings[0].find("same.param:2: CAL_ACC0_XOFF repeats line 1 with the same value"), std::string::npos) << g->warnings[0];
}

TEST(DecalParams, RotationCodesMustBeWholeAndValuesPlausible) {
  const std::pair<const char*, const char*> cases[] = {
      {"CAL_ACC0_XOFF 0.1\nCAL_ACC0_ROT 2.5\n", "r.param:2: CAL_ACC0_ROT = 2.5 is not a rotation code: those are whole numbers"},
      {"AHRS_ORIENTATION 1000\n", "r.param:1: AHRS_ORIENTATION = 1000 is not a rotation code"},
      {"CAL_ACC0_XSCALE 1e9\n", "r.param:1: CAL_ACC0_XSCALE = 1e+09 is absurd for a scale"},
      {"CAL_MAG1_YOFF -400\n", "r.param:1: CAL_MAG1_YOFF = -400 is absurd for a magnetometer offset, gauss"},
      // 5 g: no firmware holds an accelerometer offset beyond 2 g (the bound was once 100 m/s^2).
      {"CAL_ACC0_XOFF 50\n", "r.param:1: CAL_ACC0_XOFF = 50 is absurd for an accelerometer offset, m/s^2 (expected -19.6133 .. 19.6133)"},
      {"INS_ACCOFFS_Y -25\n", "r.param:1: INS_ACCOFFS_Y = -25 is absurd for an accelerometer offset"},
      {"INS_ACC2SCAL_Z -1\n", "r.param:1: INS_ACC2SCAL_Z = -1 is absurd for a scale"},
      {"COMPASS_OFS3_X 1e7\n", "r.param:1: COMPASS_OFS3_X = 1e+07 is absurd for a compass offset, mGauss"},
      {"COMPASS_ODI_Y 9\n", "r.param:1: COMPASS_ODI_Y = 9 is absurd for an off-diagonal term"},
      {"COMPASS_EXTERNAL 0.5\n", "r.param:1: COMPASS_EXTERNAL = 0.5 is not a whole number"},
  };
  for (const auto& [text, want] : cases) {
    auto f = parse_param_file(text, "r.param");
    ASSERT_TRUE(f) << f.error().message;
    auto d = check_decal_params(*f);
    ASSERT_FALSE(d) << text;
    EXPECT_NE(d.error().message.find(want), std::string::npos) << d.error().message;
  }
  // What calibrations write is accepted: "not calibrated" zeros, PX4's -1 rotation, small terms.
  auto ok = check_decal_params(*parse_param_file(
      "CAL_ACC0_ROT -1\nCAL_ACC0_XSCALE 1.02\nINS_ACCSCAL_X 0\nCOMPASS_DIA_X 0\nCOMPASS_OFS_X -350\nCOMPASS_SCALE 0\n"
      "SENS_BOARD_Y_OFF -1.5\nCAL_MAG0_ID 396809\nSYS_AUTOSTART 4001\nANY_OTHER 1e30\n", "ok.param"));
  ASSERT_TRUE(ok) << ok.error().message;
  EXPECT_EQ(ok->firmwares, (std::vector<Firmware>{Firmware::kPx4, Firmware::kArduPilot}));
}

// The decalibration's table (PX4's list) and the compass check's (ArduPilot's, written from its
// rotate()) agree on every code both list, but 38: PX4 has roll 90, pitch 68, yaw 293, ArduPilot
// 90, 68.8, 293.3 (its ArduPilot decalibration takes ArduPilot's).
TEST(Rotations, ThePx4AndArduPilotListsAgree) {
  for (int code = 0; code <= 40; ++code) {
    auto px4 = rotation_from_enum(code);
    const SensorRotation* ap = ardupilot_rotation(code);
    ASSERT_TRUE(px4 && ap) << code;
    const double gap = (*px4 - ap->matrix()).cwiseAbs().maxCoeff();
    if (code == 38)
      EXPECT_GT(gap, 0.005) << code;
    else
      EXPECT_LT(gap, 1e-12) << code << " " << ap->name;
  }
}

TEST(Rotations, EnumMatchesHandWrittenMatrices) {
  EXPECT_TRUE(rotation_from_enum(2)->isApprox(yaw90(), 1e-15));
  EXPECT_TRUE(rotation_from_enum(8)->isApprox(roll180(), 1e-15));
  EXPECT_TRUE(rotation_from_enum(0)->isIdentity(0));
  EXPECT_FALSE(rotation_from_enum(41));
  EXPECT_FALSE(rotation_from_enum(-3));
}

}  // namespace
}  // namespace imucal

// The motor/power compensation the firmware added is undone at the reading's current or
// throttle: PX4 m = R·S·(raw + p·c − off), p = throttle or current in kA (CAL_MAG_COMP_TYP 1, 2);
// ArduPilot m = M·(s·(r + OFS)) + MOT·u in mGauss (COMPASS_MOTCT 1 throttle, 2 current in A).
namespace imucal {
namespace {

TEST(Decalibrate, Px4PowerCompensationIsUndoneAtTheReadingsLoad) {
  for (int typ : {1, 2}) {
    ParamSet p{{"CAL_MAG0_XOFF", 0.1}, {"CAL_MAG0_YOFF", -0.2}, {"CAL_MAG0_ZOFF", 0.05}, {"CAL_MAG0_XSCALE", 1.05},
               {"CAL_MAG0_YSCALE", 0.97}, {"CAL_MAG0_ZSCALE", 1.01}, {"CAL_MAG0_XODIAG", 0.02}, {"CAL_MAG0_YODIAG", -0.01},
               {"CAL_MAG0_ZODIAG", 0.015}, {"CAL_MAG0_ROT", -1}, {"SENS_BOARD_ROT", 0}, {"CAL_MAG0_XCOMP", 3.5},
               {"CAL_MAG0_YCOMP", -1.25}, {"CAL_MAG0_ZCOMP", 6.0}, {"CAL_MAG_COMP_TYP", static_cast<double>(typ)}};
    auto fc = firmware_calibration(p, {SensorKind::kMag, 0});
    ASSERT_TRUE(fc) << fc.error().message;
    EXPECT_EQ(fc->comp_source, typ == 1 ? "throttle" : "current");
    EXPECT_TRUE(fc->warnings.empty());
    Mat3 S;
    S << 1.05, 0.02, -0.01, 0.02, 0.97, 0.015, -0.01, 0.015, 1.01;
    const Vec3 off(0.1, -0.2, 0.05), c(3.5, -1.25, 6.0);
    for (const Vec3& raw : {Vec3(0.2, -0.1, 0.4), Vec3(-0.3, 0.25, 0.1)})
      for (double u : {0.0, 0.6, 1.0, 32.0}) {
        const double power = typ == 1 ? u : u / 1000.0;
        const Vec3 logged = S * (raw + power * c - off);
        EXPECT_LT((fc->to_raw(logged, u) - raw).norm(), 1e-12) << "typ " << typ << " u " << u;
      }
  }
  auto second = firmware_calibration(ParamSet{{"CAL_MAG0_XOFF", 0}, {"CAL_MAG_COMP_TYP", 3}}, {SensorKind::kMag, 0});
  ASSERT_TRUE(second);
  EXPECT_TRUE(second->comp_source.empty());
  ASSERT_EQ(second->warnings.size(), 1u);
  EXPECT_NE(second->warnings[0].find("not undone"), std::string::npos);
}

TEST(Decalibrate, ArduPilotMotorCompensationIsUndoneAtTheReadingsLoad) {
  for (int ct : {1, 2}) {
    ParamSet p{{"COMPASS_OFS2_X", 120}, {"COMPASS_OFS2_Y", -35}, {"COMPASS_OFS2_Z", 60}, {"COMPASS_DIA2_X", 1.04},
               {"COMPASS_DIA2_Y", 0.98}, {"COMPASS_DIA2_Z", 1.0}, {"COMPASS_ODI2_X", 0.01}, {"COMPASS_ODI2_Y", -0.02},
               {"COMPASS_ODI2_Z", 0.03}, {"COMPASS_SCALE2", 1.1}, {"COMPASS_MOT2_X", 4.0}, {"COMPASS_MOT2_Y", -2.5},
               {"COMPASS_MOT2_Z", 9.0}, {"COMPASS_MOTCT", static_cast<double>(ct)}, {"AHRS_ORIENTATION", 0}};
    auto fc = firmware_calibration(p, {SensorKind::kMag, 1});
    ASSERT_TRUE(fc) << fc.error().message;
    EXPECT_EQ(fc->comp_source, ct == 1 ? "throttle" : "current");
    Mat3 M;
    M << 1.04, 0.01, -0.02, 0.01, 0.98, 0.03, -0.02, 0.03, 1.0;
    const Vec3 ofs(120, -35, 60), mot(4.0, -2.5, 9.0);
    for (const Vec3& raw_mG : {Vec3(200, -100, 400), Vec3(-300, 250, 100)})
      for (double u : {0.0, 0.6, 1.0, 32.0}) {
        const Vec3 m_mG = M * (1.1 * (raw_mG + ofs)) + mot * u;
        EXPECT_LT((fc->to_raw(m_mG / 1000, u) - raw_mG / 1000).norm(), 1e-12) << "ct " << ct << " u " << u;
      }
  }
}

}  // namespace
}  // namespace imucal
