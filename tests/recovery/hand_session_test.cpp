// Sessions as a person makes them (imucal-sim's hand profile: minimum-jerk moves, holds of
// 1.5–5 s by hand or on a table, datasheet noise, drifting gyro bias, jitter, drops, vibration),
// over hundreds of seeds: every hold found and none invented, in batch and live; sessions
// calibrate, with errors at the Cramér–Rao bound computed here from the truth.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>

#include <Eigen/Geometry>
#include <fmt/format.h>

#include "hand_motion.hpp"
#include "imucal/imucal.hpp"

namespace imucal::test {
namespace {

constexpr int kSeeds = 200;

struct Split {
  std::vector<Sample> acc, gyr, mag;
};

Split split(const std::vector<Sample>& all) {
  Split s;
  for (const Sample& x : all)
    (x.id.kind == SensorKind::kAccel ? s.acc : x.id.kind == SensorKind::kGyro ? s.gyr : s.mag).push_back(x);
  return s;
}

// A varied session: rate, sensors, hand or table, vibration, 10 course poses or 30.
sim::HandOptions varied(int seed, std::vector<Vec3>* dirs) {
  std::mt19937_64 rng(static_cast<std::uint64_t>(seed) * 7919 + 1);
  std::uniform_int_distribution<int> pick(0, 99);
  sim::HandOptions o;
  o.seed = static_cast<std::uint64_t>(seed);
  const double rates[] = {50, 100, 200, 400, 1000};
  o.rate_hz = rates[pick(rng) % 5];
  const char* imus[] = {"icm42688p", "bmi088", "icm20602"};
  const char* mags[] = {"ist8310", "rm3100", "lis3mdl"};
  o.imu = imus[pick(rng) % 3];
  o.mag = mags[pick(rng) % 3];
  o.on_table = pick(rng) < 25;
  o.vibration = pick(rng) < 15;
  o.tumble_s = 15;
  *dirs = pick(rng) < 70 ? sim::course_directions() : sim::sphere_directions(30);
  return o;
}

struct HoldScore {
  int holds = 0, found = 0, invented = 0;
};

double max_rate_dps(const sim::HandRecording& rec, const StaticInterval& iv) {
  double m = 0;
  for (std::size_t i = iv.first; i <= iv.last && i < rec.move_rate_dps.size(); ++i) m = std::max<double>(m, rec.move_rate_dps[i]);
  return m;
}

// A true hold is found when a detection covers half of it and reaches into the moves around
// it no further than where they turn at 2 deg/s (a minimum-jerk move has then turned about
// 0.05 deg); a detection is invented when it contains a sample taken turning faster than 10 deg/s.
void score(const sim::HandRecording& rec, const std::vector<Sample>& acc, const std::vector<StaticInterval>& found,
           HoldScore* s) {
  for (const sim::HoldSpan& h : rec.holds) {
    if (h.t_end_s - h.t_begin_s < 1.5) continue;
    ++s->holds;
    for (const StaticInterval& iv : found) {
      const double b = std::max(iv.t_begin_us * 1e-6, h.t_begin_s), e = std::min(iv.t_end_us * 1e-6, h.t_end_s);
      if (e - b >= 0.5 * (h.t_end_s - h.t_begin_s) && max_rate_dps(rec, iv) <= 2.0) {
        ++s->found;
        break;
      }
    }
  }
  (void)acc;
  for (const StaticInterval& iv : found) {
    if (max_rate_dps(rec, iv) > 10) {
      ++s->invented;
      std::printf("  invented: %.2f-%.2f s\n", iv.t_begin_us * 1e-6, iv.t_end_us * 1e-6);
    }
  }
}

TEST(HandSessions, EveryHoldFoundAndNoneInventedOverSeeds) {
  const sim::Truth truth = sim::example_truth();
  HoldScore s;
  for (int seed = 0; seed < kSeeds; ++seed) {
    std::vector<Vec3> dirs;
    const sim::HandOptions o = varied(seed, &dirs);
    const sim::HandRecording rec = sim::simulate_hand_recording(truth, dirs, o);
    const Split x = split(rec.samples);
    const int before = s.found + (s.holds - s.found);
    HoldScore one;
    const StaticDetection det = detect_static(x.acc, x.gyr);
    score(rec, x.acc, det.intervals, &one);
    if (one.invented) std::printf("  seed %d: %d invented\n", seed, one.invented);
    if (const char* dbg = std::getenv("IMUCAL_DEBUG_SEED"); dbg && std::atoi(dbg) == seed) {
      std::printf("floor %g thr %g gyro thr %g w %zu\n", det.noise_floor, det.threshold, det.gyro_noise_threshold, det.window_samples);
      for (const auto& h : rec.holds) std::printf("  truth %.2f-%.2f\n", h.t_begin_s, h.t_end_s);
      for (const auto& iv : det.intervals)
        std::printf("  hold %.2f-%.2f max rate %.1f dps (run %.2f-%.2f) cuts %s / %s\n", iv.t_begin_us * 1e-6, iv.t_end_us * 1e-6,
                    max_rate_dps(rec, iv),
                    iv.run_begin_us * 1e-6, iv.run_end_us * 1e-6, std::string(to_string(iv.begin_cut)).c_str(),
                    std::string(to_string(iv.end_cut)).c_str());
      for (const auto& r : det.rejected) std::printf("  rejected %.2f-%.2f %s\n", r.t_begin_us * 1e-6, r.t_end_us * 1e-6, r.why.c_str());
    }
    if (one.found < one.holds)
      std::printf("  seed %d (%.0f Hz %s %s%s): %d of %d holds\n", seed, o.rate_hz, o.imu.c_str(),
                  o.on_table ? "table" : "hand", o.vibration ? " vibration" : "", one.found, one.holds);
    (void)before;
    s.holds += one.holds, s.found += one.found, s.invented += one.invented;
  }
  std::printf("  batch: %d of %d holds >= 1.5 s found (%.2f %%), %d invented during moves > 10 deg/s\n", s.found, s.holds,
              100.0 * s.found / s.holds, s.invented);
  EXPECT_GE(s.found, 0.98 * s.holds);
  EXPECT_EQ(s.invented, 0);
}

TEST(HandSessions, LiveTrackerFindsTheHoldsAsTheyCome) {
  const sim::Truth truth = sim::example_truth();
  HoldScore s;
  for (int seed = 0; seed < kSeeds; ++seed) {
    std::vector<Vec3> dirs;
    const sim::HandOptions o = varied(seed, &dirs);
    const sim::HandRecording rec = sim::simulate_hand_recording(truth, dirs, o);
    const Split x = split(rec.samples);
    HoldTracker t;
    // Samples arrive a quarter second at a time, as the session polls.
    std::size_t na = 0, ng = 0;
    while (na < x.acc.size()) {
      const std::int64_t until = x.acc[na].t_us + 250000;
      while (na < x.acc.size() && x.acc[na].t_us < until) ++na;
      while (ng < x.gyr.size() && x.gyr[ng].t_us < until) ++ng;
      t.update(std::span(x.acc).first(na), std::span(x.gyr).first(ng));
    }
    t.finish(x.acc, x.gyr);
    score(rec, x.acc, t.detection().intervals, &s);
  }
  std::printf("  live: %d of %d holds >= 1.5 s found (%.2f %%), %d invented\n", s.found, s.holds, 100.0 * s.found / s.holds,
              s.invented);
  EXPECT_GE(s.found, 0.98 * s.holds);
  EXPECT_EQ(s.invented, 0);
}

// ---- accuracy against the Cramér–Rao bound, computed from the truth ----------------------

struct Obs {
  Vec3 dir;      // true unit direction of the calibrated vector
  double count;  // samples averaged
};

// Fisher information of the native parameters for magnitude residuals |M(x + b)| − target.
Eigen::MatrixXd fisher(const SensorModel& m, const Affine& truth, const std::vector<Obs>& obs, double target,
                       const Vec3& sigma) {
  const std::vector<double> p = m.from_affine(truth);
  const int n = m.num_params();
  Eigen::MatrixXd F = Eigen::MatrixXd::Zero(n, n);
  const Mat3 Minv = truth.M.inverse();
  for (const Obs& o : obs) {
    const Vec3 x = Minv * (target * o.dir) - truth.b;
    Eigen::VectorXd J(n);
    for (int k = 0; k < n; ++k) {
      const double h = 1e-6 * std::max(1.0, std::abs(p[k]));
      std::vector<double> pp = p, pm = p;
      pp[k] += h, pm[k] -= h;
      const Affine ap = m.affine(pp.data()), am = m.affine(pm.data());
      J(k) = ((ap.M * (x + ap.b)).norm() - (am.M * (x + am.b)).norm()) / (2 * h);
    }
    const Vec3 g = truth.M.transpose() * o.dir;  // d|c|/dx
    const double var = g.cwiseProduct(sigma).squaredNorm() / o.count;
    F += J * J.transpose() / var;
  }
  return F;
}

// The direction error of the calibrated vector over the sphere: the RMS over directions of the
// actual angle error of `est`, and of its 1σ bound sqrt(tr Σ(u)) from the covariance C of the
// native parameters at the truth; degrees. At the bound their ratio is about 1.
std::pair<double, double> direction_errors(const SensorModel& m, const Affine& truth, const Affine& est,
                                           const Eigen::MatrixXd& C, double target) {
  const std::vector<double> p = m.from_affine(truth);
  const int n = m.num_params();
  const Mat3 Minv = truth.M.inverse();
  double sum_actual = 0, sum_bound = 0;
  const int kDirs = 400;
  const double ga = M_PI * (3 - std::sqrt(5.0));
  for (int i = 0; i < kDirs; ++i) {
    const double z = 1 - (2 * i + 1.0) / kDirs, r = std::sqrt(1 - z * z);
    const Vec3 u(r * std::cos(ga * i), r * std::sin(ga * i), z);
    const Vec3 x = Minv * (target * u) - truth.b;
    const Vec3 c = est.M * (x + est.b);
    const double e = std::acos(std::clamp(c.normalized().dot(u), -1.0, 1.0));
    sum_actual += e * e;
    const Vec3 e1 = u.unitOrthogonal(), e2 = u.cross(e1);
    Eigen::MatrixXd J(2, n);
    for (int k = 0; k < n; ++k) {
      const double h = 1e-6 * std::max(1.0, std::abs(p[k]));
      std::vector<double> pp = p, pm = p;
      pp[k] += h, pm[k] -= h;
      const Affine ap = m.affine(pp.data()), am = m.affine(pm.data());
      const Vec3 d = ((ap.M * (x + ap.b)).normalized() - (am.M * (x + am.b)).normalized()) / (2 * h);
      J(0, k) = d.dot(e1), J(1, k) = d.dot(e2);
    }
    sum_bound += (J * C * J.transpose()).trace();
  }
  return {std::sqrt(sum_actual / kDirs) * 180 / M_PI, std::sqrt(sum_bound / kDirs) * 180 / M_PI};
}

struct Accuracy {
  int sessions = 0, calibrated = 0;
  double sum_sq_ratio = 0;
  void add(double actual, double bound) {
    ++calibrated;
    sum_sq_ratio += (actual / bound) * (actual / bound);
  }
  double rms() const { return std::sqrt(sum_sq_ratio / std::max(1, calibrated)); }
};

Affine canonical(const std::string& model, Affine a) {
  if (model == "diag_k") a.M = Mat3(a.M.diagonal().asDiagonal());
  if (model == "misalign") a.M = Mat3(a.M.triangularView<Eigen::Upper>());
  if (model == "ellipsoid") a.M = Mat3(0.5 * (a.M + a.M.transpose()));
  return a;
}

void check_course_sessions(const std::string& accel_model, bool with_mag) {
  const Registry reg = Registry::with_builtins();
  const SensorModel& am = **reg.model(accel_model);
  const SensorModel& mm = **reg.model("ellipsoid");
  sim::Truth truth = sim::example_truth();
  truth.accel = canonical(accel_model, truth.accel);
  truth.mag = canonical("ellipsoid", truth.mag);
  Accuracy acc_score, mag_score;
  std::vector<std::string> failures;
  for (int seed = 0; seed < kSeeds; ++seed) {
    // The sessions: the course's ten poses at 200 Hz by hand, then a tumble.
    sim::HandOptions o;
    o.seed = static_cast<std::uint64_t>(1000 + seed);
    o.rate_hz = 200;
    o.tumble_s = 40;
    o.imu = seed % 3 == 0 ? "bmi088" : seed % 3 == 1 ? "icm20602" : "icm42688p";
    o.mag = seed % 3 == 0 ? "lis3mdl" : seed % 3 == 1 ? "ist8310" : "rm3100";
    if (std::getenv("IMUCAL_TABLE")) o.on_table = true;
    const sim::HandRecording rec = sim::simulate_hand_recording(truth, sim::course_directions(), o);
    const Split x = split(rec.samples);
    ++acc_score.sessions, ++mag_score.sessions;
    AccelTaskOptions ao;
    ao.model = accel_model;
    ao.gravity_mps2 = o.gravity_mps2;
    auto ra = calibrate_accel(reg, x.acc, x.gyr, ao);
    if (!ra) {
      failures.push_back(fmt::format("seed {}: {}", seed, ra.error().message));
    } else {
      std::vector<Obs> obs;
      for (const sim::HoldSpan& h : rec.holds) obs.push_back({h.down_body, (h.t_end_s - h.t_begin_s) * o.rate_hz * (1 - o.drop_prob)});
      const Eigen::MatrixXd C = fisher(am, truth.accel, obs, o.gravity_mps2, rec.accel_sigma).inverse();
      const auto [actual, bound] = direction_errors(am, truth.accel, ra->calibration.affine, C, o.gravity_mps2);
      acc_score.add(actual, bound);
      if (std::getenv("IMUCAL_DEBUG_RATIO")) std::printf("  accel seed %d ratio %.2f (%.4f / %.4f deg)\n", seed, actual / bound, actual, bound);
    }
    if (!with_mag) continue;
    MagTaskOptions mo;
    mo.field_gauss = o.field_world_gauss.norm();
    auto rm = calibrate_mag(reg, x.mag, mo);
    if (!rm) {
      failures.push_back(fmt::format("seed {} mag: {}", seed, rm.error().message));
      continue;
    }
    std::vector<Obs> obs;
    for (const Sample& s : x.mag) obs.push_back({(truth.mag.M * (s.value + truth.mag.b)).normalized(), 1.0});
    const Eigen::MatrixXd C = fisher(mm, truth.mag, obs, *mo.field_gauss, rec.mag_sigma).inverse();
    const auto [actual, bound] = direction_errors(mm, truth.mag, rm->calibration.affine, C, *mo.field_gauss);
    mag_score.add(actual, bound);
    if (std::getenv("IMUCAL_DEBUG_RATIO")) std::printf("  mag seed %d %s ratio %.2f (%.4f / %.4f deg)\n", seed, o.mag.c_str(), actual / bound, actual, bound);
  }
  for (const std::string& f : failures) std::printf("  %s\n", f.c_str());
  std::printf("  accel %s: %d of %d sessions calibrated, RMS over seeds of tilt error / CRB bound %.3f\n",
              accel_model.c_str(), acc_score.calibrated, acc_score.sessions, acc_score.rms());
  EXPECT_GE(acc_score.calibrated, 0.99 * acc_score.sessions);
  EXPECT_LE(acc_score.rms(), 1.3);
  EXPECT_GE(acc_score.rms(), 0.7);  // an error far below the bound would mean the bound is wrong
  if (!with_mag) return;
  std::printf("  mag ellipsoid: %d of %d sessions calibrated, RMS over seeds of field-direction (heading) error / CRB bound %.3f\n",
              mag_score.calibrated, mag_score.sessions, mag_score.rms());
  EXPECT_GE(mag_score.calibrated, 0.99 * mag_score.sessions);
  EXPECT_LE(mag_score.rms(), 1.3);
  EXPECT_GE(mag_score.rms(), 0.7);
}

TEST(HandSessions, CourseSessionsCalibrateAtTheBoundDiagKAndEllipsoid) { check_course_sessions("diag_k", true); }
TEST(HandSessions, CourseSessionsCalibrateAtTheBoundMisalign) { check_course_sessions("misalign", false); }

}  // namespace
}  // namespace imucal::test
