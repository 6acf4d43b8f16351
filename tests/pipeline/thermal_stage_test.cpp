// Thermal compensation through the pipeline: simulated still warm-ups (imucal-sim's physics:
// datasheet noise and drift, a known cubic per axis, the Earth's rotation in the gyro) written
// as a PX4 ULog and as an ArduPilot DataFlash log (with and without an INS_TCAL1 correction the
// firmware applied), calibrated as imucal-batch does. Over many seeds the coefficients are within
// 3 sigma of the truth as often as a normal distribution says, and sigma is neither too small
// nor too large (RMS of (estimate - truth)/sigma near 1).
#include <gtest/gtest.h>

#include <cmath>

#include "pipeline_fixture.hpp"
#include "warmup_logs.hpp"

namespace imucal::test {
namespace {

// Truth polynomial (constant first) moved to the fit's reference temperature.
Eigen::MatrixXd recentre(const Eigen::MatrixXd& c, double from, double to) {
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(c.rows(), std::max<Eigen::Index>(c.cols(), 4));
  const double d = to - from;
  for (int k = 0; k < c.cols(); ++k)
    for (int j = 0; j <= k; ++j) {
      double binom = 1;
      for (int i = 0; i < j; ++i) binom = binom * (k - i) / (i + 1);
      out.col(k - j) += c.col(k) * binom * std::pow(d, j);
    }
  return out;
}

struct Pulls {
  std::vector<double> z;
  void add(double est, double truth, double sigma) { z.push_back((est - truth) / sigma); }
  double rms() const {
    double s = 0;
    for (double x : z) s += x * x;
    return std::sqrt(s / static_cast<double>(z.size()));
  }
  std::size_t beyond(double k) const {
    std::size_t n = 0;
    for (double x : z) n += std::abs(x) > k;
    return n;
  }
};

const ThermalResult* find(const InputResult& r, ThermalSensor s) {
  for (const ThermalResult& t : r.thermal)
    if (t.sensor == s) return &t;
  return nullptr;
}

// Adds each fitted coefficient's pull against the truth (rows: axes; columns from `first`).
void add_pulls(const ThermalResult& t, const Eigen::MatrixXd& truth_at_tref, int first, Pulls* p) {
  for (int a = 0; a < t.poly.axes(); ++a)
    for (int k = first; k <= t.poly.order(); ++k) p->add(t.poly.coeff(a, k), truth_at_tref(a, k), t.sigma(a, k));
}

struct SeedPulls {
  Pulls accel, gyro, baro;
};

// One warm-up through calibrate_input, its pulls added.
void run_seed(std::uint32_t seed, bool dataflash, bool tcal_active, SeedPulls* pulls) {
  sim::WarmupOptions o;
  o.seed = seed;
  o.duration_s = 900;
  o.rate_hz = 50;
  const sim::WarmupRecording w = sim::simulate_warmup(o, sim::example_truth().accel);
  sim::ArduPilotWarmupState fw;
  if (tcal_active) fw.tcal = sim::example_active_tcal(w);
  const std::string path = tmp_path("warmup_" + std::to_string(seed) + (dataflash ? ".bin" : ".ulg"));
  write_text(path, dataflash ? sim::warmup_dataflash(w, fw) : sim::warmup_ulog(w));
  const Registry reg = Registry::with_builtins();
  auto r = calibrate_input(reg, path, PipelineOptions{});
  ASSERT_TRUE(r.has_value()) << r.error().message;
  ASSERT_FALSE(r->thermal_reason.empty()) << "a still warm-up is recognised";
  EXPECT_TRUE(r->calibrations.empty() && r->failures.empty()) << "no sphere fit is tried on one orientation";
  const ThermalResult* acc = find(*r, ThermalSensor::kAccel);
  const ThermalResult* gyr = find(*r, ThermalSensor::kGyro);
  const ThermalResult* bar = find(*r, ThermalSensor::kBaro);
  ASSERT_TRUE(acc && gyr && bar) << "accel, gyro and baro fitted";
  const sim::ThermalTruth& t = w.truth;
  // The accelerometer's offset is zero where the existing calibration was made (25 degC).
  Eigen::MatrixXd ta = recentre(t.accel, t.tref_degc, acc->poly.tref_degc);
  Eigen::Matrix<double, 3, 4> at_zero = t.accel;
  const double dz = acc->zero_at_degc - t.tref_degc;
  const Vec3 zero_offset = at_zero.col(0) + dz * (at_zero.col(1) + dz * (at_zero.col(2) + dz * at_zero.col(3)));
  ta.col(0) -= zero_offset;
  add_pulls(*acc, ta, 0, &pulls->accel);
  // The gyro's constant is its whole reading at rest: the bias and the Earth's rotation.
  Eigen::Matrix<double, 3, 4> tg = t.gyro;
  tg.col(0) += t.earth_rate_rps;
  add_pulls(*gyr, recentre(tg, t.tref_degc, gyr->poly.tref_degc), 0, &pulls->gyro);
  add_pulls(*bar, recentre(t.baro, t.tref_degc, bar->poly.tref_degc), 1, &pulls->baro);
}

void expect_honest(const Pulls& p, const char* what) {
  ASSERT_FALSE(p.z.empty());
  const double frac3 = static_cast<double>(p.beyond(3)) / static_cast<double>(p.z.size());
  EXPECT_LE(frac3, 0.03) << what << ": " << p.beyond(3) << " of " << p.z.size() << " coefficients beyond 3 sigma";
  EXPECT_GT(p.rms(), 0.6) << what << ": sigma too large (RMS pull " << p.rms() << ")";
  EXPECT_LT(p.rms(), 1.5) << what << ": sigma too small (RMS pull " << p.rms() << ")";
  EXPECT_EQ(p.beyond(5), 0u) << what;
}

TEST(ThermalStage, UlogWarmupsRecoverTheTruthWithHonestSigma) {
  SeedPulls p;
  for (std::uint32_t seed = 1; seed <= 20; ++seed) run_seed(seed, false, false, &p);
  expect_honest(p.accel, "accel");
  expect_honest(p.gyro, "gyro");
  expect_honest(p.baro, "baro");
  std::printf("ULog warm-ups, 20 seeds: RMS pull accel %.2f, gyro %.2f, baro %.2f\n", p.accel.rms(), p.gyro.rms(), p.baro.rms());
}

TEST(ThermalStage, DataflashWarmupsUndoTheFirmwaresCorrection) {
  SeedPulls p;
  for (std::uint32_t seed = 101; seed <= 110; ++seed) run_seed(seed, true, seed % 2 == 0, &p);
  expect_honest(p.accel, "accel");
  expect_honest(p.gyro, "gyro");
  std::printf("DataFlash warm-ups, 10 seeds (5 with INS_TCAL1 applied): RMS pull accel %.2f, gyro %.2f\n", p.accel.rms(), p.gyro.rms());
}

TEST(ThermalStage, ACalibrationSessionIsNotAWarmup) {
  // A hand-held session of poses: the temperature does not move, nothing thermal runs.
  const Streams s = course_session(sim::example_truth(), 3);
  const std::string path = write_csv("thermal_not_warmup.csv", s);
  const Registry reg = Registry::with_builtins();
  auto r = calibrate_input(reg, path, PipelineOptions{});
  ASSERT_TRUE(r.has_value());
  EXPECT_TRUE(r->thermal_reason.empty());
  EXPECT_TRUE(r->thermal.empty());
  EXPECT_FALSE(r->calibrations.empty());
  // Asked for, on an input with no temperature: refused with the reason.
  PipelineOptions on;
  on.thermal.mode = ThermalTaskOptions::Mode::kOn;
  auto r2 = calibrate_input(reg, path, on);
  ASSERT_TRUE(r2.has_value());
  ASSERT_EQ(r2->thermal_refused.size(), 1u);
  EXPECT_NE(r2->thermal_refused[0].reason.find("no sensor temperature"), std::string::npos) << r2->thermal_refused[0].reason;
}

TEST(ThermalStage, ANarrowRangeIsRefusedWithTheSpan) {
  sim::WarmupOptions o;
  o.duration_s = 300;
  o.rate_hz = 50;
  o.temp_start_degc = 30;
  o.temp_end_degc = 32;
  const sim::WarmupRecording w = sim::simulate_warmup(o, sim::example_truth().accel);
  const std::string path = tmp_path("warmup_narrow.ulg");
  write_text(path, sim::warmup_ulog(w));
  const Registry reg = Registry::with_builtins();
  auto auto_run = calibrate_input(reg, path, PipelineOptions{});
  ASSERT_TRUE(auto_run.has_value());
  EXPECT_TRUE(auto_run->thermal_reason.empty()) << "2 degC is not a warm-up";
  PipelineOptions on;
  on.thermal.mode = ThermalTaskOptions::Mode::kOn;
  auto r = calibrate_input(reg, path, on);
  ASSERT_TRUE(r.has_value());
  EXPECT_TRUE(r->thermal.empty());
  ASSERT_FALSE(r->thermal_refused.empty());
  EXPECT_NE(r->thermal_refused[0].reason.find("at least 5.0 degC"), std::string::npos) << r->thermal_refused[0].reason;
}

}  // namespace
}  // namespace imucal::test
