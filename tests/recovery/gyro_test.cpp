// The gyroscope from a person's session (imucal-sim's hand profile with a known gyro scale,
// misalignment and drifting bias): recovered within 3σ over many seeds; a rotation-poor session
// says what it cannot determine and keeps honest σ; imu_tk's real Xsens recording (raw counts)
// turns each hold's gravity into the next one's.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "hand_motion.hpp"
#include "imucal/imucal.hpp"

namespace imucal::test {
namespace {

struct Split {
  std::vector<Sample> acc, gyr;
};

Split split(const std::vector<Sample>& all) {
  Split s;
  for (const Sample& x : all) {
    if (x.id.kind == SensorKind::kAccel) s.acc.push_back(x);
    if (x.id.kind == SensorKind::kGyro) s.gyr.push_back(x);
  }
  return s;
}

// The truth in gyro_misalign's native terms: calibrated = T K (raw + b), b = −bias.
Mat3 gyro_truth_M() {
  Mat3 T;
  T << 1, 0.004, -0.006, 0.003, 1, 0.005, -0.002, 0.007, 1;
  return T * Vec3(1.012, 0.985, 1.021).asDiagonal();
}

struct GyroRun {
  Expected<SensorResult> result;
  GyroReport report;
  std::vector<double> truth;
};

GyroRun run(std::uint64_t seed, const std::vector<Vec3>& dirs, double rate_hz, bool truth_accel = false, bool table = false) {
  const Registry reg = Registry::with_builtins();
  sim::HandOptions o;
  if (truth_accel) o.random_yaw = false, o.pose_error_deg = 0;  // turns about body y only
  o.seed = seed;
  o.rate_hz = rate_hz;
  o.tumble_s = 0;
  o.gyro_M = gyro_truth_M();
  o.gyro_bias_walk_rps_rts = 2e-5;
  if (const char* e = std::getenv("IMUCAL_GYRO_SWAY_DEG")) o.sway_deg = std::atof(e);
  if (table || std::getenv("IMUCAL_GYRO_TABLE")) o.on_table = true, o.gyro_bias_walk_rps_rts = 0;  // no hand, no drift
  const sim::HandRecording rec = sim::simulate_hand_recording(sim::example_truth(), dirs, o);
  const Split x = split(rec.samples);
  GyroRun out{make_error(ErrorCode::kInsufficientData, "accelerometer failed"), {}, {}};
  out.truth = (*reg.model("gyro_misalign"))->from_affine(Affine{gyro_truth_M(), -rec.gyro_bias_mean_rps});
  if (truth_accel || std::getenv("IMUCAL_GYRO_TRUTH_ACCEL")) {  // poses that cannot calibrate the accelerometer: its truth, and the holds
    StaticDetection d = detect_static(x.acc, x.gyr);
    if (std::getenv("IMUCAL_GYRO_TRUE_HOLDS")) {  // diagnostics: the simulator's exact hold spans
      d.intervals.clear();
      for (const auto& h : rec.holds) {
        StaticInterval iv;
        auto at = [&](double t_s) {
          return static_cast<std::size_t>(std::lower_bound(x.acc.begin(), x.acc.end(), static_cast<std::int64_t>(t_s * 1e6),
                                                           [](const Sample& a, std::int64_t t) { return a.t_us < t; }) - x.acc.begin());
        };
        iv.first = at(h.t_begin_s), iv.last = std::min(x.acc.size() - 1, at(h.t_end_s));
        if (iv.last <= iv.first + 10) continue;
        iv.t_begin_us = x.acc[iv.first].t_us, iv.t_end_us = x.acc[iv.last].t_us;
        d.intervals.push_back(iv);
      }
    }
    out.result = calibrate_gyro(reg, x.acc, x.gyr, d.intervals, sim::example_truth().accel, GyroTaskOptions{}, &out.report);
    return out;
  }
  AccelTaskOptions ao;
  ao.model = "misalign";
  auto acc = calibrate_accel(reg, x.acc, x.gyr, ao);
  if (!acc) return out;
  out.result = calibrate_gyro(reg, x.acc, x.gyr, acc->detection->intervals, acc->calibration.affine, GyroTaskOptions{},
                              &out.report);
  return out;
}

TEST(Gyro, RecoveredWithinThreeSigmaOverSeeds) {
  const auto dirs = sim::sphere_directions(20);
  std::vector<double> sum_z2(12, 0.0), sum_z(12, 0.0);
  int runs = 0, worse = 0;
  for (std::uint64_t seed = 0; seed < 40; ++seed) {
    GyroRun g = run(seed, dirs, 200);
    ASSERT_TRUE(g.result) << "seed " << seed << ": " << g.result.error().message;
    const Calibration& c = g.result->calibration;
    ASSERT_TRUE(g.report.observability.undetermined.empty()) << "seed " << seed;
    for (int k = 0; k < 12; ++k) {
      const double z = (c.params[k] - g.truth[k]) / c.sigma[k];
      sum_z2[k] += z * z;
      sum_z[k] += z;
      if (std::getenv("IMUCAL_GYRO_PULLS") && std::abs(z) > 2.5) std::printf("    seed %d %d z %.2f\n", (int)seed, k, z);
      if (std::abs(z) > 3) ++worse;
    }
    EXPECT_LT(g.result->after.rms, g.result->before.rms);
    ++runs;
  }
  const Registry reg = Registry::with_builtins();
  const auto names = (*reg.model("gyro_misalign"))->param_names();
  for (int k = 0; k < 12; ++k) {
    const double rms_z = std::sqrt(sum_z2[k] / runs);
    std::printf("  %-4s RMS of (estimate - truth)/sigma over %d seeds: %.2f (mean %+.2f)\n", names[k].c_str(), runs, rms_z,
                sum_z[k] / runs);
    // sigma: the hold directions', the angle random walk's and the removed bias's (a line
    // through nearby holds: the hand's sway averages out), and a sandwich over the residuals
    // (neighbouring transitions share a hold). Measured 0.66-0.97.
    EXPECT_LT(rms_z, 1.3) << names[k];
    EXPECT_GT(rms_z, 0.4) << names[k];  // a sigma far too large would hide nothing but say little
  }
  // 3σ holds for 99.7 % of normal errors: up to 3 % of 480 allowed.
  EXPECT_LE(worse, 15);
}

TEST(Gyro, RotationPoorSessionSaysWhatItCannotDetermine) {
  // Poses only in the x–z plane of gravity directions: the board turns about y only.
  std::vector<Vec3> dirs;
  for (int i = 0; i < 8; ++i) dirs.emplace_back(std::sin(i * M_PI / 4), 0, -std::cos(i * M_PI / 4));
  GyroRun g = run(7, dirs, 200, true);
  ASSERT_TRUE(g.result) << g.result.error().message;
  const auto& und = g.report.observability.undetermined;
  std::printf("  rotation about y only: determined");
  for (const auto& n : g.report.observability.determined) std::printf(" %s", n.c_str());
  std::printf("; not determined");
  for (const auto& n : und) std::printf(" %s", n.c_str());
  std::printf("; rotation per axis %.0f %.0f %.0f deg\n", g.report.observability.rotation_deg_per_axis.x(),
              g.report.observability.rotation_deg_per_axis.y(), g.report.observability.rotation_deg_per_axis.z());
  EXPECT_FALSE(und.empty());
  EXPECT_NE(std::find(g.report.observability.determined.begin(), g.report.observability.determined.end(), "sy"),
            g.report.observability.determined.end());
  ASSERT_FALSE(g.result->warnings.empty());
  // What it does report is still honest: sy within 4σ.
  const Calibration& c = g.result->calibration;
  EXPECT_LT(std::abs(c.params[7] - g.truth[7]), 4 * c.sigma[7]);
}

TEST(Gyro, RotationPoorSessionsKeepHonestSigmaForWhatTheyDetermine) {
  // Turns about y only, the same way each time, 50 seeds: sy and tzy are determined (or tzy held
  // at the guess with its prior); how honest their sigma is. Here the bias removed over every
  // transition carries one shared error into sy, and a hand's sway in the rhythm of the poses
  // would pass for bias unless the accelerometer's view of it is taken out of each hold's mean.
  std::vector<Vec3> dirs;
  for (int i = 0; i < 8; ++i) dirs.emplace_back(std::sin(i * M_PI / 4), 0, -std::cos(i * M_PI / 4));
  double sum_z2[2] = {0, 0};
  const int idx[2] = {7, 5};  // sy, tzy in gyro_misalign's order
  int runs = 0;
  for (std::uint64_t seed = 100; seed < 150; ++seed) {
    GyroRun g = run(seed, dirs, 200, true);
    ASSERT_TRUE(g.result) << g.result.error().message;
    const Calibration& c = g.result->calibration;
    if (std::getenv("IMUCAL_GYRO_TRANS")) {
      std::printf("    seed %d determined:", (int)seed);
      for (const auto& n : g.report.observability.determined) std::printf(" %s", n.c_str());
      std::printf("\n");
      for (int k = 0; k < 12; ++k) std::printf("      %d est %.5f truth %.5f sigma %.2g\n", k, c.params[k], g.truth[k], c.sigma[k]);
    }
    if (std::getenv("IMUCAL_GYRO_TRANS"))
      for (const auto& t : g.report.transitions)
        std::printf("    seed %d  %.2f..%.2f s rot %.2f axis %.3f %.3f %.3f before %.4f after %.4f deg\n", (int)seed, t.t_from_us * 1e-6,
                    t.t_to_us * 1e-6, t.rotation_deg, t.axis.x(), t.axis.y(), t.axis.z(), t.error_before_deg, t.error_after_deg);
    for (int j = 0; j < 2; ++j) {
      const double z = (c.params[idx[j]] - g.truth[idx[j]]) / c.sigma[idx[j]];
      sum_z2[j] += z * z;
      if (std::getenv("IMUCAL_GYRO_PULLS"))
        std::printf("    seed %d %s est %.6f truth %.6f sigma %.2g z %.2f\n", (int)seed, j ? "tzy" : "sy", c.params[idx[j]], g.truth[idx[j]],
                    c.sigma[idx[j]], z);
    }
    ++runs;
  }
  for (int j = 0; j < 2; ++j) {
    const double rms_z = std::sqrt(sum_z2[j] / runs);
    std::printf("  rotation-poor, %s: RMS of (estimate - truth)/sigma over %d seeds: %.2f\n", j == 0 ? "sy" : "tzy", runs, rms_z);
    // Measured 1.00 (sy), 1.03 (tzy) over 50 seeds; 2.6 and 1.3 (20 seeds) before the sway came
    // out of the holds' mean rates (a few seeds off by 6 sigma).
    EXPECT_LT(rms_z, 1.3);
    EXPECT_GT(rms_z, 0.5);
  }
}

TEST(Gyro, RotationsThatDetermineNothingAreAClearError) {
  // On a table, turned about y in 45-degree steps: not one term reaches 1 % (this once crashed
  // in the decomposition of an empty information matrix).
  std::vector<Vec3> dirs;
  for (int i = 0; i < 8; ++i) dirs.emplace_back(std::sin(i * M_PI / 4), 0, -std::cos(i * M_PI / 4));
  int refused = 0;
  for (std::uint64_t seed = 100; seed < 110; ++seed) {
    GyroRun g = run(seed, dirs, 200, true, true);
    if (g.result) continue;
    ++refused;
    EXPECT_NE(g.result.error().message.find("determine none of the gyro's scales"), std::string::npos) << g.result.error().message;
  }
  EXPECT_GT(refused, 0);
}

TEST(Gyro, XsensRecordingTurnsEachHoldIntoTheNext) {
  const std::string dir = std::string(IMUCAL_SHARED_DATA) + "/imu_tk_xsens";
  if (!std::filesystem::exists(dir)) GTEST_SKIP() << dir << " is absent: the real-data test needs ../shared/data";
  const Registry reg = Registry::with_builtins();
  SampleBuffer a, g;
  ReaderOptions ga;
  ga.sensor = SensorKind::kGyro;
  ASSERT_TRUE(read_file(reg, dir + "/xsens_acc.mat", a));
  ASSERT_TRUE(read_file(reg, dir + "/xsens_gyro.mat", g, ga));
  AccelTaskOptions ao;
  ao.model = "misalign";
  ao.gravity_mps2 = 9.81744;
  auto acc = calibrate_accel(reg, a.samples(), g.samples(), ao);
  ASSERT_TRUE(acc) << acc.error().message;
  GyroReport rep;
  auto r = calibrate_gyro(reg, a.samples(), g.samples(), acc->detection->intervals, acc->calibration.affine,
                          GyroTaskOptions{}, &rep);
  ASSERT_TRUE(r) << r.error().message;
  std::printf("  Xsens gyro: %zu transitions, direction error RMS %.3f -> %.3f deg (max %.3f); scale %.4g %.4g %.4g rad/s per count\n",
              rep.transitions.size(), r->before.rms, r->after.rms, r->after.max, r->calibration.affine.M(0, 0),
              r->calibration.affine.M(1, 1), r->calibration.affine.M(2, 2));
  for (const GyroTransition& t : rep.transitions)
    std::printf("    %7.2f-%7.2f s: turned %6.1f deg, error %.3f -> %.3f deg\n", t.t_from_us * 1e-6, t.t_to_us * 1e-6,
                t.rotation_deg, t.error_before_deg, t.error_after_deg);
  EXPECT_EQ(r->calibration.raw_unit, "counts");
  EXPECT_GE(rep.transitions.size(), 30u);
  EXPECT_LT(r->after.rms, 0.5 * r->before.rms);
  EXPECT_LT(r->after.rms, 1.0);  // degrees over transitions of about 90 deg
}

}  // namespace
}  // namespace imucal::test

namespace imucal::test {
namespace {

// The live session's gyro: its bias alone from the holds, over seeds, against the simulated
// bias averaged over those holds; its sigma (from the holds' spread) is honest.
TEST(Gyro, BiasFromHoldsIsTheTruthWithinItsSigma) {
  double sum_z2 = 0;
  int n = 0;
  for (std::uint64_t seed = 0; seed < 60; ++seed) {
    sim::HandOptions o;
    o.seed = seed;
    o.tumble_s = 0;
    const sim::HandRecording rec = sim::simulate_hand_recording(sim::example_truth(), sim::course_directions(), o);
    const Split x = split(rec.samples);
    std::vector<std::pair<std::int64_t, std::int64_t>> spans;
    for (const StaticInterval& iv : detect_static(x.acc, x.gyr).intervals) spans.emplace_back(iv.t_begin_us, iv.t_end_us);
    auto g = gyro_bias_from_holds(x.gyr, spans, nullptr);
    ASSERT_TRUE(g) << "seed " << seed << ": " << g.error().message;
    EXPECT_EQ(g->calibration.model, "gyro_bias");
    const Vec3 est = -g->calibration.affine.b;
    for (int k = 0; k < 3; ++k) {
      const double z = (est(k) - rec.gyro_bias_mean_rps(k)) / g->calibration.sigma[k];
      sum_z2 += z * z;
      ++n;
    }
    EXPECT_LT(g->after.rms, g->before.rms);
  }
  const double rms_z = std::sqrt(sum_z2 / n);
  std::printf("  gyro bias from holds: RMS of (estimate - truth)/sigma over %d axes: %.2f\n", n, rms_z);
  EXPECT_LT(rms_z, 1.6);
  EXPECT_GT(rms_z, 0.3);
}

TEST(Gyro, BiasNeedsTwoHolds) {
  std::vector<Sample> gyro;
  for (int i = 0; i < 100; ++i) gyro.push_back(Sample{i * 10000, {SensorKind::kGyro, 0}, Vec3(0.01, 0, 0)});
  const std::vector<std::pair<std::int64_t, std::int64_t>> one{{0, 500000}};
  auto g = gyro_bias_from_holds(gyro, one, nullptr);
  ASSERT_FALSE(g);
  EXPECT_NE(g.error().message.find("at least 2 still holds"), std::string::npos);
}

}  // namespace
}  // namespace imucal::test
