// The text of a result: every parameter in the units of the printed M and b. Synthetic data
// with a known truth: the printed offsets are the truth's b in the raw unit (also after the
// course's normalisation), and raw counts print the M entries with their unit.
#include <gtest/gtest.h>

#include <random>
#include <regex>

#include "imucal/imucal.hpp"
#include "simulate.hpp"

namespace imucal {
namespace {

const ParamView& find(const std::vector<ParamView>& v, const std::string& name) {
  for (const ParamView& p : v)
    if (p.name == name) return p;
  static ParamView none;
  ADD_FAILURE() << "no parameter " << name;
  return none;
}

TEST(ResultText, NormalizedMagnetometerOffsetsInGauss) {
  const Registry reg = Registry::with_builtins();
  std::mt19937_64 rng(11);
  const sim::Truth t = sim::example_truth();
  auto m = calibrate_mag_vectors(reg, sim::simulate_mag_sphere(t.mag, 4000, 0.48, 0.002, rng), MagTaskOptions{});
  ASSERT_TRUE(m) << m.error().message;
  const Calibration& c = m->calibration;
  ASSERT_TRUE(c.normalized);
  ASSERT_NE(c.normalization, 1.0);
  const std::vector<ParamView> pv = display_params(c);
  const char* b[3] = {"bx", "by", "bz"};
  for (int i = 0; i < 3; ++i) {
    const ParamView& p = find(pv, b[i]);
    EXPECT_EQ(p.unit, "gauss");
    EXPECT_NEAR(p.value, t.mag.b(i), 4 * p.sigma + 1e-9) << b[i];  // the truth, in gauss
    EXPECT_NEAR(p.value, c.affine.b(i), 1e-12);                    // and the b column
  }
  // E is dimensionless and the legend says how it makes the printed M.
  EXPECT_EQ(find(pv, "exx").unit, "");
  const Mat3 M = c.affine.M * c.normalization - Mat3::Identity();
  EXPECT_NEAR(find(pv, "exx").value, M(0, 0), 1e-9);
  EXPECT_NEAR(find(pv, "exy").value, M(0, 1), 1e-9);
  const std::string text = m->brief();
  EXPECT_NE(text.find("M = (I + E) / "), std::string::npos) << text;
  EXPECT_NE(text.find("M in 1/gauss, b in gauss"), std::string::npos) << text;
  // Every parameter line ends its offsets with the unit.
  std::smatch sm;
  ASSERT_TRUE(std::regex_search(text, sm, std::regex(R"(bx =\s+(\S+) ± \S+\s+gauss)"))) << text;
  EXPECT_NEAR(std::stod(sm[1]), c.affine.b(0), 1e-5);
  // The residual in gauss as well as normalized.
  EXPECT_NE(text.find("gauss: RMS"), std::string::npos) << text;
}

TEST(ResultText, RawCountsShowTheMatrixEntriesWithTheirUnit) {
  const Registry reg = Registry::with_builtins();
  std::mt19937_64 rng(2);
  // A sensor reading 0.0024 m/s^2 per count with an offset of 33000 counts.
  Affine truth;
  truth.M = Vec3(0.00241, 0.00242, 0.00240).asDiagonal();
  truth.b << -33124, -33275, -32364;
  AccelTaskOptions ao;
  ao.raw_unit = "counts";
  auto a = calibrate_accel_points(reg, sim::simulate_feature_points(truth, sim::sphere_directions(20), 9.80665, 2.0, 200, rng), ao);
  ASSERT_TRUE(a) << a.error().message;
  const std::vector<ParamView> pv = display_params(a->calibration);
  EXPECT_EQ(find(pv, "kx").unit, "m/s^2 per count");
  EXPECT_NEAR(find(pv, "kx").value, 0.00241, 4 * find(pv, "kx").sigma);
  EXPECT_NEAR(find(pv, "kx").value, a->calibration.affine.M(0, 0), 1e-15);
  EXPECT_EQ(find(pv, "bz").unit, "counts");
  EXPECT_NEAR(find(pv, "bz").value, -32364, 4 * find(pv, "bz").sigma);
  const std::string text = a->brief();
  EXPECT_EQ(text.find("sx ="), std::string::npos) << text;  // not the meaningless M - 1
  EXPECT_NE(text.find("no residual before"), std::string::npos) << text;
  EXPECT_EQ(text.find("→"), std::string::npos) << text;  // no counts-vs-m/s^2 "before"
}

TEST(ResultText, SiScalesAreSaidToBeMMinusOne) {
  const Registry reg = Registry::with_builtins();
  std::mt19937_64 rng(4);
  const sim::Truth t = sim::example_truth();
  Affine diag = t.accel;
  diag.M = Mat3(t.accel.M.diagonal().asDiagonal());
  auto a = calibrate_accel_points(reg, sim::simulate_feature_points(diag, sim::sphere_directions(20), 9.80665, 0.02, 200, rng), {});
  ASSERT_TRUE(a);
  const ParamView& sx = find(display_params(a->calibration), "sx");
  EXPECT_EQ(sx.unit, "");
  EXPECT_NEAR(sx.value, a->calibration.affine.M(0, 0) - 1, 1e-12);
  EXPECT_NEAR(sx.value, diag.M(0, 0) - 1, 4 * sx.sigma);
  EXPECT_NE(a->brief().find("s dimensionless, M = diag(1 + s); b in m/s^2"), std::string::npos) << a->brief();
}

}  // namespace
}  // namespace imucal
