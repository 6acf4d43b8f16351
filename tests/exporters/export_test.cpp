// Exporters: export → each firmware's forward formula (written here independently) → the
// calibrated vectors agree with imucal's to 1e-6 relative. Unrepresentable results are refused
// unless projected, and the projection's error is reported.
#include <gtest/gtest.h>

#include <map>
#include <random>
#include <sstream>

#include "imucal/imucal.hpp"
#include "simulate.hpp"

namespace imucal {
namespace {

InputResult calibrated(const std::string& accel_model, bool normalized_mag) {
  const Registry reg = Registry::with_builtins();
  InputResult r;
  r.imucal_version = "test";
  r.input = "synthetic";
  std::mt19937_64 rng(5);
  sim::Truth t = sim::example_truth();
  AccelTaskOptions ao;
  ao.model = accel_model;
  auto a = calibrate_accel_points(reg, sim::simulate_feature_points(t.accel, sim::sphere_directions(24), 9.80665, 0.02, 200, rng), ao);
  EXPECT_TRUE(a) << a.error().message;
  r.calibrations.push_back(*a);
  MagTaskOptions mo;
  if (!normalized_mag) mo.field_gauss = 0.48;
  auto m = calibrate_mag_vectors(reg, sim::simulate_mag_sphere(t.mag, 3000, 0.48, 0.002, rng), mo);
  EXPECT_TRUE(m) << m.error().message;
  m->calibration.sensor.instance = 1;
  r.calibrations.push_back(*m);
  return r;
}

// What PX4 would apply (docs/models.md, "Undoing the autopilot's calibration"), with R = I.
Vec3 px4_accel(const ParamSet& p, const Vec3& raw) {
  const Vec3 off(p.at("CAL_ACC0_XOFF"), p.at("CAL_ACC0_YOFF"), p.at("CAL_ACC0_ZOFF"));
  const Vec3 k(p.at("CAL_ACC0_XSCALE"), p.at("CAL_ACC0_YSCALE"), p.at("CAL_ACC0_ZSCALE"));
  return (raw - off).cwiseProduct(k);
}
Vec3 px4_mag(const ParamSet& p, const Vec3& raw) {
  Mat3 S;
  S << p.at("CAL_MAG1_XSCALE"), p.at("CAL_MAG1_XODIAG"), p.at("CAL_MAG1_YODIAG"), p.at("CAL_MAG1_XODIAG"),
      p.at("CAL_MAG1_YSCALE"), p.at("CAL_MAG1_ZODIAG"), p.at("CAL_MAG1_YODIAG"), p.at("CAL_MAG1_ZODIAG"), p.at("CAL_MAG1_ZSCALE");
  return S * (raw - Vec3(p.at("CAL_MAG1_XOFF"), p.at("CAL_MAG1_YOFF"), p.at("CAL_MAG1_ZOFF")));
}
// What ArduPilot would apply (docs/models.md, the ArduPilot rows), R = I, compass in mGauss.
Vec3 ap_accel(const ParamSet& p, const Vec3& raw) {
  return (raw - Vec3(p.at("INS_ACCOFFS_X"), p.at("INS_ACCOFFS_Y"), p.at("INS_ACCOFFS_Z")))
      .cwiseProduct(Vec3(p.at("INS_ACCSCAL_X"), p.at("INS_ACCSCAL_Y"), p.at("INS_ACCSCAL_Z")));
}
Vec3 ap_mag_gauss(const ParamSet& p, const Vec3& raw_g) {
  Mat3 M;
  M << p.at("COMPASS_DIA2_X"), p.at("COMPASS_ODI2_X"), p.at("COMPASS_ODI2_Y"), p.at("COMPASS_ODI2_X"), p.at("COMPASS_DIA2_Y"),
      p.at("COMPASS_ODI2_Z"), p.at("COMPASS_ODI2_Y"), p.at("COMPASS_ODI2_Z"), p.at("COMPASS_DIA2_Z");
  double s = p.at("COMPASS_SCALE2");
  if (!(s >= 1 / 1.5 && s <= 1.5)) s = 1;
  const Vec3 ofs(p.at("COMPASS_OFS2_X"), p.at("COMPASS_OFS2_Y"), p.at("COMPASS_OFS2_Z"));
  return M * (s * (raw_g * 1000 + ofs)) / 1000;
}

void expect_close(const Vec3& a, const Vec3& b) { EXPECT_LT((a - b).norm(), 1e-6 * b.norm()) << a.transpose() << " vs " << b.transpose(); }

TEST(Export, Px4AndArduPilotRoundTripThroughTheirOwnFormulas) {
  for (bool normalized : {false, true}) {
    const InputResult r = calibrated("diag_k", normalized);
    const Registry reg = Registry::with_builtins();
    auto px4 = (*reg.exporter("px4"))->render(r, {});
    auto ap = (*reg.exporter("ardupilot"))->render(r, {});
    ASSERT_TRUE(px4) << px4.error().message;
    ASSERT_TRUE(ap) << ap.error().message;
    EXPECT_EQ(px4->rfind("# Onboard parameters", 0), 0u);
    auto pp = parse_param_text(*px4, "px4"), pa = parse_param_text(*ap, "ap");
    ASSERT_TRUE(pp && pa);
    const Calibration& ca = r.calibrations[0].calibration;
    Calibration cm = r.calibrations[1].calibration;
    if (normalized) cm.affine.M *= cm.normalization;  // exported in gauss at the raw field strength
    for (const Vec3& raw : {Vec3(0.3, -0.2, -9.6), Vec3(9.7, 0.4, 0.1), Vec3(-5, 6, 5.5)}) {
      expect_close(px4_accel(*pp, raw), ca.apply(raw));
      expect_close(ap_accel(*pa, raw), ca.apply(raw));
    }
    for (const Vec3& raw : {Vec3(0.3, -0.1, 0.2), Vec3(-0.1, 0.45, 0.05), Vec3(0.2, 0.2, -0.3)}) {
      expect_close(px4_mag(*pp, raw), cm.apply(raw));
      expect_close(ap_mag_gauss(*pa, raw), cm.apply(raw));
    }
  }
}

TEST(Export, MisalignmentIsRefusedUnlessProjected) {
  const InputResult r = calibrated("misalign", false);
  const Registry reg = Registry::with_builtins();
  auto refused = (*reg.exporter("px4"))->render(r, {});
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("per-axis accelerometer scales"), std::string::npos) << refused.error().message;
  EXPECT_NE(refused.error().message.find("--project"), std::string::npos);
  ExportOptions o;
  o.allow_projection = true;
  auto projected = (*reg.exporter("ardupilot"))->render(r, o);
  ASSERT_TRUE(projected) << projected.error().message;
  EXPECT_NE(projected->find("# projected: cross-axis terms"), std::string::npos);
  const Projection p = project_diagonal(r.calibrations[0].calibration.affine);
  EXPECT_FALSE(p.exact);
  EXPECT_GT(p.angle_deg, 0.05);  // the truth has ~0.3 deg of cross-axis coupling
  EXPECT_LT(p.angle_deg, 2.0);
}

TEST(Export, SymmetricProjectionKeepsMagnitudes) {
  Affine a;
  a.M << 1.05, 0.03, -0.02, 0.0, 0.95, 0.04, 0.0, 0.0, 1.02;  // upper-triangular (misalign form)
  a.b << 0.1, 0.2, 0.3;
  const Projection p = project_symmetric(a);
  EXPECT_FALSE(p.exact);
  EXPECT_TRUE(p.affine.M.isApprox(p.affine.M.transpose(), 1e-12));
  EXPECT_TRUE((p.affine.M.transpose() * p.affine.M).isApprox(a.M.transpose() * a.M, 1e-12));
  EXPECT_LT(p.magnitude_rel, 1e-12);
}

TEST(Export, RawCountsAndGravityOneAreNotFirmwareParameters) {
  InputResult r = calibrated("diag_k", false);
  r.calibrations[0].calibration.raw_unit = "counts";
  const Registry reg = Registry::with_builtins();
  auto e = (*reg.exporter("px4"))->render(r, {});
  ASSERT_FALSE(e);
  EXPECT_NE(e.error().message.find("counts"), std::string::npos);
}

// PX4 and ArduPilot match a slot to a sensor by device id: the slot the log matched, its id,
// and never two calibrations in one slot.
TEST(Export, DeviceSlotChoosesTheSlotAndWritesTheId) {
  InputResult r = calibrated("diag_k", false);
  const Registry reg = Registry::with_builtins();
  const ParamSet log{{"CAL_ACC0_ID", 111}, {"CAL_ACC1_ID", 0}, {"CAL_ACC2_ID", 3932170}, {"INS_ACC_ID", 5}, {"INS_ACC2_ID", 3932170}};
  r.calibrations[0].device = find_device_slot(log, Firmware::kPx4, SensorKind::kAccel, 3932170, -1);
  ASSERT_TRUE(r.calibrations[0].device);
  EXPECT_EQ(r.calibrations[0].device->slot, 2);
  auto px4 = (*reg.exporter("px4"))->render(r, {});
  ASSERT_TRUE(px4) << px4.error().message;
  const ParamSet p = *parse_param_text(*px4, "px4");
  EXPECT_EQ(p.at("CAL_ACC2_ID"), 3932170);
  EXPECT_TRUE(p.count("CAL_ACC2_XOFF") && !p.count("CAL_ACC0_XOFF"));
  EXPECT_FALSE(p.count("CAL_MAG1_ID"));  // no device known for the magnetometer: no id line
  // ArduPilot's slot 1 is INS_ACC2_*; a PX4 device id is not written to ArduPilot.
  EXPECT_EQ(find_device_slot(log, Firmware::kArduPilot, SensorKind::kAccel, 3932170, -1)->slot, 1);
  auto ap = (*reg.exporter("ardupilot"))->render(r, {});
  ASSERT_TRUE(ap);
  EXPECT_EQ(ap->find("INS_ACC_ID,"), std::string::npos);
  EXPECT_NE(ap->find("px4's numbering"), std::string::npos);
  // Unknown id: no slot from the id, the first free one instead; nothing known at all: none.
  EXPECT_EQ(find_device_slot(log, Firmware::kPx4, SensorKind::kAccel, 42, -1)->slot, 1);
  EXPECT_FALSE(find_device_slot({}, Firmware::kPx4, SensorKind::kAccel, 0, -1));
  // A stream without an id gets the id of the slot whose parameters calibrated it.
  auto d = find_device_slot(log, Firmware::kArduPilot, SensorKind::kAccel, 0, 0);
  EXPECT_EQ(d->device_id, 5u);
  EXPECT_EQ(d->slot, 0);
  EXPECT_EQ(device_id_param(Firmware::kArduPilot, SensorKind::kMag, 2), "COMPASS_DEV_ID3");
  // Two calibrations for one slot are refused.
  r.calibrations.push_back(r.calibrations[0]);
  auto twice = (*reg.exporter("px4"))->render(r, {});
  ASSERT_FALSE(twice);
  EXPECT_NE(twice.error().message.find("same PX4 slot"), std::string::npos);
}

}  // namespace
}  // namespace imucal

namespace imucal {
namespace {

// A gyroscope result as calibrate_gyro makes it (rad/s in and out).
SensorResult gyro_result(const Mat3& M, const Vec3& b, int instance) {
  SensorResult s;
  s.calibration.sensor = SensorId{SensorKind::kGyro, instance};
  s.calibration.model = "gyro_misalign";
  s.calibration.raw_unit = s.calibration.calibrated_unit = "rad/s";
  s.calibration.affine = Affine{M, b};
  return s;
}

std::map<std::string, double> lines_of(const std::string& text, char sep) {
  std::map<std::string, double> v;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) {
    if (l.empty() || l[0] == '#') continue;
    std::vector<std::string> f;
    std::stringstream ls(l);
    for (std::string x; std::getline(ls, x, sep);) f.push_back(x);
    if (sep == '\t') v[f[2]] = std::stod(f[3]);
    else v[f[0]] = std::stod(f[1]);
  }
  return v;
}

// PX4 (Gyroscope.hpp: corrected = raw - offset) and ArduPilot (raw - INS_GYROFFS) store offsets
// alone: what they apply equals imucal's calibration when it has no scale; otherwise --project.
TEST(Export, GyroOffsetsReproduceTheFirmwaresCorrection) {
  const Registry reg = Registry::with_builtins();
  InputResult r;
  r.imucal_version = "test";
  r.input = "synthetic";
  r.calibrations = {gyro_result(Mat3::Identity(), Vec3(0.012, -0.02, 0.005), 0), gyro_result(Mat3::Identity(), Vec3(-0.003, 0.001, 0.04), 1)};
  auto px4 = (*reg.exporter("px4"))->render(r, {});
  auto ap = (*reg.exporter("ardupilot"))->render(r, {});
  ASSERT_TRUE(px4 && ap) << (px4 ? ap.error().message : px4.error().message);
  const auto p = lines_of(*px4, '\t');
  const auto a = lines_of(*ap, ',');
  const Vec3 raw(0.3, -0.1, 0.02);
  for (int inst = 0; inst < 2; ++inst) {
    const std::string pp = "CAL_GYRO" + std::to_string(inst) + "_", ap_pre = inst == 0 ? "INS_GYROFFS_" : "INS_GYR2OFFS_";
    const Vec3 px4_off(p.at(pp + "XOFF"), p.at(pp + "YOFF"), p.at(pp + "ZOFF"));
    const Vec3 ap_off(a.at(ap_pre + "X"), a.at(ap_pre + "Y"), a.at(ap_pre + "Z"));
    const Vec3 want = r.calibrations[inst].calibration.apply(raw);
    EXPECT_LT((raw - px4_off - want).norm(), 1e-9) << inst;
    EXPECT_LT((raw - ap_off - want).norm(), 1e-9) << inst;
  }
  Mat3 M = Mat3::Identity();
  M(0, 1) = 0.004;
  M(2, 2) = 1.02;
  r.calibrations = {gyro_result(M, Vec3(0.01, 0, 0), 0)};
  auto refused = (*reg.exporter("px4"))->render(r, {});
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("stores only gyro offsets"), std::string::npos) << refused.error().message;
  ExportOptions o;
  o.allow_projection = true;
  auto projected = (*reg.exporter("ardupilot"))->render(r, o);
  ASSERT_TRUE(projected) << projected.error().message;
  EXPECT_NE(projected->find("projected: scale and misalignment (largest |M - I| = 0.02) dropped"), std::string::npos) << *projected;
  EXPECT_NEAR(lines_of(*projected, ',').at("INS_GYROFFS_X"), -0.01, 1e-12);
}

}  // namespace
}  // namespace imucal
