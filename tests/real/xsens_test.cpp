// The real Xsens recording of imu_tk (raw counts): holds found, the fit converges, and the
// residual over the feature points is small. Skips, saying why, when ../shared is absent.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "imucal/imucal.hpp"
#include "support/test_util.hpp"

namespace imucal {
namespace {

const std::string kDir = std::string(IMUCAL_SHARED_DATA) + "/imu_tk_xsens";

struct Xsens {
  std::vector<Sample> acc, gyro;
};

Xsens load() {
  const Registry reg = Registry::with_builtins();
  SampleBuffer a, g;
  ReaderOptions ga;
  ga.sensor = SensorKind::kGyro;
  EXPECT_EQ(*read_file(reg, kDir + "/xsens_acc.mat", a), "imutk_text");
  EXPECT_TRUE(read_file(reg, kDir + "/xsens_gyro.mat", g, ga));
  EXPECT_TRUE(a.warnings().empty());
  return {a.samples(), g.samples()};
}

TEST(Xsens, DetectorFindsTheHoldsAndTheFitConverges) {
  if (!std::filesystem::exists(kDir)) GTEST_SKIP() << kDir << " is absent: the real-data test needs ../shared/data";
  const Xsens x = load();
  ASSERT_EQ(x.acc.size(), 51175u);
  const StaticDetection d = detect_static(x.acc, x.gyro, {});
  // imu_tk's detector finds 38 (counting the initial 51 s); ours must agree closely.
  EXPECT_GE(d.intervals.size(), 36u);
  EXPECT_LE(d.intervals.size(), 40u);
  EXPECT_GT((d.intervals[0].t_end_us - d.intervals[0].t_begin_us) * 1e-6, 45.0);  // the initial still period

  const Registry reg = Registry::with_builtins();
  double rms[2] = {0, 0};
  int i = 0;
  for (const std::string model : {"diag_k", "misalign"}) {
    AccelTaskOptions o;
    o.model = model;
    o.gravity_mps2 = 9.81744;  // imu_tk's demo value
    auto r = calibrate_accel(reg, x.acc, x.gyro, o);
    ASSERT_TRUE(r) << r.error().message;
    EXPECT_EQ(r->summary.termination, Termination::kConverged) << r->summary.message;
    // Scale about 1/414 counts per m/s², offset about 33000 counts.
    for (int a = 0; a < 3; ++a) {
      EXPECT_NEAR(r->calibration.affine.M(a, a), 1 / 414.0, 0.1 / 414.0);
      EXPECT_NEAR(r->calibration.affine.b(a), -33000, 1500);
    }
    rms[i++] = r->after.rms;
    std::printf("  Xsens %-8s: %zu feature points, RMS |a|-g %.5f m/s^2, max %.5f m/s^2\n", model.c_str(),
                r->points.size(), r->after.rms, r->after.max);
  }
  // Bound: one sample's noise is about 3.3 counts = 0.008 m/s^2 and a hold averages >= 280
  // samples (<= 0.0005 m/s^2), so what remains is model error; 0.005 m/s^2 (0.05 % of g)
  // is what a MEMS accelerometer's unmodelled non-linearity allows, about 5x what we get.
  EXPECT_LT(rms[1], 0.005);
  EXPECT_LT(rms[1], rms[0]);  // the axis non-orthogonality is real and the full model sees it
}

}  // namespace
}  // namespace imucal
