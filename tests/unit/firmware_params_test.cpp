// Undoing the autopilot's calibration, tested against independent implementations of each
// firmware's forward formula (shared/docs/firmware.md §b), written here in the firmware's
// own notation.
#include <gtest/gtest.h>

#include <cmath>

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

TEST(Rotations, EnumMatchesHandWrittenMatrices) {
  EXPECT_TRUE(rotation_from_enum(2)->isApprox(yaw90(), 1e-15));
  EXPECT_TRUE(rotation_from_enum(8)->isApprox(roll180(), 1e-15));
  EXPECT_TRUE(rotation_from_enum(0)->isIdentity(0));
  EXPECT_FALSE(rotation_from_enum(41));
  EXPECT_FALSE(rotation_from_enum(-3));
}

}  // namespace
}  // namespace imucal
