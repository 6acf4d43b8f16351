// The exported thermal parameters, read back as a ground station would and evaluated with the
// firmwares' own formulas written out here (PX4 TemperatureCompensation::calc_thermal_offsets_3D
// and _1D; ArduPilot AP_InertialSensor_TCal::correct_sensor), reproduce the fitted offsets.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <random>

#include "imucal/imucal.hpp"
#include "imucal/input_result.hpp"

namespace imucal {
namespace {

ThermalResult random_fit(ThermalSensor s, int instance, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  ThermalResult t;
  t.sensor = s;
  t.instance = instance;
  t.device_id = 2490378 + static_cast<std::uint32_t>(instance);
  const int axes = s == ThermalSensor::kBaro ? 1 : 3, order = s == ThermalSensor::kBaro ? 5 : 3;
  t.poly.tmin_degc = 12 + 3 * u(rng);
  t.poly.tmax_degc = 58 + 3 * u(rng);
  t.poly.tref_degc = 0.5 * (t.poly.tmin_degc + t.poly.tmax_degc);
  t.poly.coeff = Eigen::MatrixXd::Zero(axes, order + 1);
  for (int a = 0; a < axes; ++a)
    for (int k = 0; k <= order; ++k) t.poly.coeff(a, k) = 1e-2 * u(rng) * std::pow(0.05, k);
  t.sigma = Eigen::MatrixXd::Zero(axes, order + 1);
  t.residual_rms.assign(static_cast<std::size_t>(axes), 0);
  return t;
}

double value(const ParamSet& p, const std::string& k) {
  auto it = p.find(k);
  EXPECT_NE(it, p.end()) << k << " is written";
  return it == p.end() ? NAN : it->second;
}

// PX4: offset = x0 + x1·dT + x2·dT² + x3·dT³ (+ x4, x5 for the baro), dT = clamp(T) − TREF.
double px4_offset(const ParamSet& p, const std::string& pre, const std::string& axis_suffix, int order, double temp) {
  const double tmin = value(p, pre + "TMIN"), tmax = value(p, pre + "TMAX"), tref = value(p, pre + "TREF");
  const double dt = (temp > tmax ? tmax : temp < tmin ? tmin : temp) - tref;
  double off = 0;
  for (int k = order; k >= 0; --k) off = off * dt + value(p, fmt::format("{}X{}{}", pre, k, axis_suffix));
  return off;
}

// ArduPilot: v −= p(T − tmid) − p(cal_temp − tmid), p(x) = (c1 + (c2 + c3·x)·x)·x·1e−6.
double ap_correction(const ParamSet& p, const std::string& pre, const std::string& which, char axis, double temp, double cal_temp) {
  const double tmin = value(p, pre + "TMIN"), tmax = value(p, pre + "TMAX");
  const double tmid = 0.5 * (tmin + tmax);
  auto poly = [&](double x) {
    const double c1 = value(p, fmt::format("{}{}1_{}", pre, which, axis)), c2 = value(p, fmt::format("{}{}2_{}", pre, which, axis)),
                 c3 = value(p, fmt::format("{}{}3_{}", pre, which, axis));
    return (c1 + (c2 + c3 * x) * x) * x * 1e-6;
  };
  temp = std::clamp(temp, tmin, tmax);
  cal_temp = std::clamp(cal_temp, tmin, tmax);
  return poly(temp - tmid) - poly(cal_temp - tmid);
}

InputResult thermal_input(std::mt19937_64& rng) {
  InputResult r;
  r.imucal_version = "test";
  r.input = "warmup.ulg";
  r.thermal_reason = "test";
  r.thermal.push_back(random_fit(ThermalSensor::kAccel, 0, rng));
  r.thermal.push_back(random_fit(ThermalSensor::kGyro, 0, rng));
  r.thermal.push_back(random_fit(ThermalSensor::kBaro, 0, rng));
  return r;
}

TEST(ThermalExport, Px4ParametersReproduceTheFit) {
  std::mt19937_64 rng(7);
  const Registry reg = Registry::with_builtins();
  for (int trial = 0; trial < 20; ++trial) {
    const InputResult r = thermal_input(rng);
    auto text = (*reg.exporter("px4"))->render(r, {});
    ASSERT_TRUE(text.has_value()) << text.error().message;
    auto p = parse_param_text(*text, "px4.params");
    ASSERT_TRUE(p.has_value()) << p.error().message;
    EXPECT_EQ(value(*p, "TC_A_ENABLE"), 1);
    EXPECT_EQ(value(*p, "TC_A0_ID"), 2490378);
    EXPECT_EQ(value(*p, "CAL_GYRO0_XOFF"), 0) << "the gyro bias lives in TC_G0_X0_*";
    for (double temp = 0; temp <= 70; temp += 2.5) {
      for (int a = 0; a < 3; ++a) {
        const std::string s = fmt::format("_{}", a);
        EXPECT_NEAR(px4_offset(*p, "TC_A0_", s, 3, temp), r.thermal[0].poly.offset(a, temp), 1e-9);
        EXPECT_NEAR(px4_offset(*p, "TC_G0_", s, 3, temp), r.thermal[1].poly.offset(a, temp), 1e-9);
      }
      EXPECT_NEAR(px4_offset(*p, "TC_B0_", "", 5, temp), r.thermal[2].poly.offset(0, temp), 1e-7);
    }
  }
}

TEST(ThermalExport, ArduPilotParametersReproduceTheFitsShape) {
  std::mt19937_64 rng(11);
  const Registry reg = Registry::with_builtins();
  for (int trial = 0; trial < 20; ++trial) {
    InputResult r = thermal_input(rng);
    // The gyro's own range differs a little: the export moves it to the accelerometer's.
    r.thermal[1].poly.tmin_degc += 0.7;
    r.thermal[1].poly.tref_degc += 0.35;
    auto text = (*reg.exporter("ardupilot"))->render(r, {});
    ASSERT_TRUE(text.has_value()) << text.error().message;
    auto p = parse_param_text(*text, "ap.param");
    ASSERT_TRUE(p.has_value()) << p.error().message;
    EXPECT_EQ(value(*p, "INS_TCAL1_ENABLE"), 1);
    const double cal_temp = 25;
    const ThermalPolynomial& acc = r.thermal[0].poly;
    for (double temp = acc.tmin_degc; temp <= acc.tmax_degc; temp += 1.5) {
      for (int a = 0; a < 3; ++a) {
        const char axis = "XYZ"[a];
        // The firmware removes the change of offset since the calibration temperature.
        EXPECT_NEAR(ap_correction(*p, "INS_TCAL1_", "ACC", axis, temp, cal_temp), acc.offset(a, temp) - acc.offset(a, cal_temp), 1e-9);
        const ThermalPolynomial& g = r.thermal[1].poly;
        // Unclamped polynomial inside both ranges: the recentred gyro gives the same change.
        if (temp >= g.tmin_degc && temp <= g.tmax_degc) {
          EXPECT_NEAR(ap_correction(*p, "INS_TCAL1_", "GYR", axis, temp, cal_temp), g.offset(a, temp) - g.offset(a, cal_temp), 1e-9);
        }
      }
    }
  }
}

}  // namespace
}  // namespace imucal
