#include "imucal/calibrate.hpp"
#include "imucal/version.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "detail/fit_needs.hpp"
#include "fit/huge_pages.hpp"
#include "detail/numeric_jacobian.hpp"
#include "imucal/plugin/algebraic_fit.hpp"
#include "detail/parallel.hpp"
#include "detail/robust_stats.hpp"
#include "detail/sphere_coverage.hpp"
#include "imucal/plugin/weighted_problem.hpp"
#include "imucal/orientation.hpp"

namespace imucal {

std::string_view version() { return IMUCAL_VERSION_STRING; }

namespace {

// A target the solver can square without overflow (1e308 leaked Ceres' "invalid value").
bool plausible_target(double v) { return v > 0 && v <= 1e6; }

}  // namespace

bool AccelTaskOptions::is_valid(std::string* why) const {
  if (!plausible_target(gravity_mps2)) {
    if (why) *why = "gravity must be a positive number of m/s^2, at most 1e6";
    return false;
  }
  return solver_options.is_valid(why) && static_options.is_valid(why);
}

bool MagTaskOptions::is_valid(std::string* why) const {
  if (field_gauss && !plausible_target(*field_gauss)) {
    if (why) *why = "field magnitude must be a positive number of gauss, at most 1e6";
    return false;
  }
  return solver_options.is_valid(why);
}

namespace {

Residuals residual_stats(std::span<const Vec3> pts, const Affine& a, double target, unsigned threads = 1) {
  struct Part {
    double ss = 0, mx = 0;
  };
  std::vector<Part> part(std::max(1u, threads));
  detail::parallel_chunks(pts.size(), std::max(1u, threads), [&](unsigned t, std::size_t lo, std::size_t hi) {
    Part q;
    for (std::size_t i = lo; i < hi; ++i) {
      const double e = a.apply(pts[i]).norm() - target;
      q.ss += e * e;
      q.mx = std::max(q.mx, std::abs(e));
    }
    part[t] = q;
  });
  Residuals r;
  double ss = 0;
  for (const Part& q : part) ss += q.ss, r.max = std::max(r.max, q.mx);
  r.n = pts.size();
  r.rms = pts.empty() ? 0 : std::sqrt(ss / static_cast<double>(pts.size()));
  return r;
}

// Initial native parameters for `model` on `pts`.
std::vector<double> initial_guess(const SensorModel& model, std::span<const Vec3> pts,
                                  double target, double si_reference, InitialGuess mode,
                                  bool course_solver, double course_bias,
                                  std::vector<std::string>* notes) {
  const int np = model.num_params();
  // A strided subsample is plenty for a starting point (the solver uses every point).
  std::vector<Vec3> sub;
  if (pts.size() > 50000) {
    const std::size_t stride = detail::subsample_stride(pts.size(), 50000);
    for (std::size_t i = 0; i < pts.size(); i += stride) sub.push_back(pts[i]);
    pts = sub;
  }
  if (mode == InitialGuess::kAuto) {
    // The course's p_init only makes sense for data already near the target units.
    std::vector<double> norms;
    for (const Vec3& x : pts) norms.push_back(x.norm());
    const double med = detail::median_inplace(norms);
    // SI-like: the data's own magnitude is near what the sensor reads in SI units (the
    // course starts from k = 1 even when its target is g = 1).
    const bool si_like = med > 0.5 * si_reference && med < 2 * si_reference;
    mode = (course_solver && si_like) ? InitialGuess::kCourse : InitialGuess::kData;
  }
  if (mode == InitialGuess::kCourse) {
    std::vector<double> p(np, 0.0);
    const auto names = model.param_names();
    for (int k = 0; k < np; ++k)
      if (names[k].size() == 2 && names[k][0] == 'b') p[k] = course_bias;
    notes->push_back("initial guess: the course's p_init (k = 1, b = " + std::to_string(course_bias) + ")");
    return p;
  }
  using plugin::QuadricFamily;
  const QuadricFamily first = np <= 6 ? QuadricFamily::kAxisAligned : QuadricFamily::kGeneral;
  for (QuadricFamily f : {first, QuadricFamily::kAxisAligned, QuadricFamily::kSphere}) {
    if (static_cast<int>(pts.size()) < plugin::min_points(f)) continue;
    auto a = plugin::fit_quadric(pts, f, target);
    if (a) {
      std::vector<double> p = model.from_affine(*a);
      std::string why;
      if (model.is_valid(p.data(), &why)) return p;
    }
  }
  // Last resort: centre on the mean, scale to the target.
  Vec3 mean = Vec3::Zero();
  for (const Vec3& x : pts) mean += x;
  mean /= static_cast<double>(pts.size());
  double rn = 0;
  for (const Vec3& x : pts) rn += (x - mean).norm();
  rn /= static_cast<double>(pts.size());
  Affine a;
  a.M = Mat3::Identity() * (rn > 0 ? target / rn : 1.0);
  a.b = -mean;
  notes->push_back("initial guess: no ellipsoid fits the points; started from their centroid");
  return model.from_affine(a);
}

// σ of each point's magnitude residual at p, from the covariance of its mean.
std::vector<double> absolute_weights(const SensorModel& model, const double* p,
                                     std::span<const Vec3> pts, std::span<const Mat3> cov) {
  const Affine a = model.affine(p);
  std::vector<double> w(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Vec3 y = a.apply(pts[i]);
    const Vec3 g = a.M.transpose() * (y / y.norm());
    const double var = g.dot(cov[i] * g);
    w[i] = var > 0 ? 1.0 / std::sqrt(var) : 1.0;
  }
  return w;
}

// Relative weights for isotropic raw noise: σ_i ∝ |Mᵀu_i|.
std::vector<double> relative_weights(const SensorModel& model, const double* p,
                                     std::span<const Vec3> pts, unsigned threads) {
  const Affine a = model.affine(p);
  const Mat3 Mt = a.M.transpose();
  std::vector<double> w;
  detail::reserve_in_huge_pages(&w, pts.size());
  w.resize(pts.size());
  std::vector<double> sums(std::max(1u, threads), 0.0);
  detail::parallel_chunks(pts.size(), std::max(1u, threads), [&](unsigned t, std::size_t lo, std::size_t hi) {
    double sum = 0;
    for (std::size_t i = lo; i < hi; ++i) {
      const Vec3 y = a.apply(pts[i]);
      const double n = y.norm();
      w[i] = n > 0 ? n / (Mt * y).norm() : 1.0;
      sum += w[i];
    }
    sums[t] = sum;
  });
  double sum = 0;
  for (double x : sums) sum += x;
  const double inv_mean = static_cast<double>(std::max<std::size_t>(1, pts.size())) / sum;
  for (double& x : w) x *= inv_mean;  // scale-free: keep cost in target units
  return w;
}

struct FitInput {
  std::string model, solver;
  std::span<const Vec3> points;
  std::vector<Mat3> cov;          // empty: unknown noise
  std::vector<std::int64_t> t_us;
  double target = 1;
  InitialGuess initial = InitialGuess::kAuto;
  SolverOptions solver_options;
  double course_bias = 0.1;
  double si_reference = 1;        // what |raw| is near for data in SI units
  bool check_orientations = false;
  bool noise_bias_correction = false;  // E|y + n| = |y| + σ²/|y|: raise the target to match
};

struct FitOutput {
  const SensorModel* model = nullptr;
  SolveSummary summary;
  std::vector<std::string> notes;
  int distinct = 0;
};

Expected<FitOutput> fit(const Registry& registry, const FitInput& in) {
  auto model = registry.model(in.model);
  if (!model) return model.error();
  auto solver = registry.solver(in.solver);
  if (!solver) return solver.error();
  FitOutput out;
  out.model = *model;
  const SensorModel& m = **model;
  if (!m.magnitude_model())
    return make_error(ErrorCode::kInvalidArgument,
                      "model " + m.name() + " is fitted from rotations, not magnitudes: use it for the gyroscope (--sensors gyro)");
  const bool course = (*solver)->name() == "course_lm";
  std::vector<double> p0 =
      initial_guess(m, in.points, in.target, in.si_reference, in.initial, course, in.course_bias, &out.notes);

  if (in.check_orientations) {
    std::vector<Vec3> dirs;
    const Affine a0 = m.affine(p0.data());
    for (const Vec3& x : in.points) dirs.push_back(a0.apply(x));
    // Directions after the initial guess (raw counts far off zero), or the raw ones when a
    // guess from few points collapses them: the larger count, so that poses held never count less.
    out.distinct = a0.M.allFinite() ? count_distinct_directions(dirs, detail::kDistinctPose_deg) : 0;
    out.distinct = std::max(out.distinct, count_distinct_directions(in.points, detail::kDistinctPose_deg));
    if (std::string unmet = detail::unmet_fit_needs(m, in.points.size(), out.distinct); !unmet.empty()) {
      return make_error(ErrorCode::kInsufficientData,
                        unmet + "; hold the board in more poses" +
                            (m.name() != "diag_k" && out.distinct >= 6 ? " or use --accel-model diag_k" : ""));
    }
  }

  MagnitudeProblem problem;
  problem.model = &m;
  problem.points = in.points;
  problem.target = in.target;
  problem.initial = p0;
  problem.t_us = in.t_us;
  std::vector<double> w;
  // course_lm reproduces the course: unweighted.
  const bool absolute = !in.cov.empty() && !course;
  const int rounds = absolute ? 2 : 1;
  for (int round = 0; round < rounds; ++round) {
    if (!course) {
      w = absolute ? absolute_weights(m, problem.initial.data(), in.points, in.cov)
                   : relative_weights(m, problem.initial.data(), in.points, in.solver_options.threads);
      problem.weights = w;
      problem.weights_absolute = absolute;
    }
    auto s = (*solver)->solve(problem, in.solver_options);
    if (!s) return s.error();
    // Keep the first round's history: it starts from the initial guess.
    if (round > 0) {
      std::vector<double> h = out.summary.cost_history;
      const int it = out.summary.iterations;
      out.summary = std::move(*s);
      out.summary.iterations += it;
      h.insert(h.end(), out.summary.cost_history.begin() + 1, out.summary.cost_history.end());
      out.summary.cost_history = h;
    } else {
      out.summary = std::move(*s);
    }
    problem.initial = out.summary.params;
  }
  if (in.noise_bias_correction && !course) {
    // Noisy vectors are longer on average: E|y + n| ≈ |y| + σ²/|y| for isotropic noise of σ
    // per axis, so fitting |y + n| to t shrinks M by (1 + σ²/t²). The least-squares solution
    // for target αt is α times the one for t (same b: the course's gravity-scaling property),
    // so the correction is exact without a second solve.
    const double s2 = out.summary.residual_sigma * out.summary.residual_sigma;
    const double alpha = 1 + s2 / (in.target * in.target);
    if (s2 > 0 && alpha > 1 + 1e-15) {
      // p' = from_affine(α·affine(p)); carry the covariance through that map's Jacobian
      // (model arithmetic only, no pass over the data).
      auto scaled = [&](const std::vector<double>& p) {
        Affine a = m.affine(p.data());
        a.M *= alpha;
        return m.from_affine(a);
      };
      const std::vector<double> p_fit = out.summary.params;
      const int np = m.num_params();
      const Eigen::MatrixXd T = detail::numeric_jacobian(
          [&](const std::vector<double>& p) {
            const std::vector<double> f = scaled(p);
            return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(f.data(), static_cast<Eigen::Index>(f.size())));
          },
          p_fit);
      out.summary.params = scaled(p_fit);
      out.summary.covariance = T * out.summary.covariance * T.transpose();
      for (int k = 0; k < np; ++k) out.summary.sigma[k] = std::sqrt(std::max(0.0, out.summary.covariance(k, k)));
      out.notes.push_back(fmt::format("noise-bias correction: M scaled by {:.9g} (|c| of noisy samples averages target + "
                                      "sigma^2/target, sigma = {:.3g})", alpha, std::sqrt(s2)));
    }
  }
  return out;
}

Calibration make_calibration(const FitOutput& f, SensorId id, const std::string& solver,
                             const std::string& raw_unit, const std::string& cal_unit) {
  Calibration c;
  c.sensor = id;
  c.model = f.model->name();
  c.solver = solver;
  c.param_names = f.model->param_names();
  c.params = f.summary.params;
  c.sigma = f.summary.sigma;
  c.covariance = f.summary.covariance;
  c.affine = f.model->affine(c.params.data());
  c.raw_unit = raw_unit;
  c.calibrated_unit = cal_unit;
  return c;
}

// A solver's refusal because the data cannot determine every parameter (finish_summary sets the cause).
bool rank_deficient(const Error& e) { return e.cause == ErrorCause::kRankDeficient; }

// Exactly-repeated readings: a frozen sensor (or a stream that repeats its last value).
Expected<void> check_frozen(std::span<const Vec3> v, std::string_view what,
                            std::vector<std::string>* warnings) {
  if (v.size() < 2) return {};
  std::size_t same = 0;
  bool all_same = true;
  for (std::size_t i = 1; i < v.size(); ++i) {
    const bool eq = v[i] == v[i - 1];
    same += eq ? 1 : 0;
    all_same = all_same && v[i] == v[0];
  }
  if (all_same) {
    return make_error(ErrorCode::kInsufficientData,
                      fmt::format("{} is frozen: all {} readings are identical ({:g}, {:g}, {:g}); check the sensor and the logging",
                                  what, v.size(), v[0].x(), v[0].y(), v[0].z()));
  }
  if (same * 10 > v.size() * 9) {
    warnings->push_back(std::string(what) + ": " + std::to_string(same) + " of " +
                        std::to_string(v.size() - 1) +
                        " consecutive readings repeat exactly (stuck or duplicated stream?)");
  }
  return {};
}

}  // namespace

Expected<SensorResult> calibrate_accel_points(const Registry& registry, std::vector<FeaturePoint> points,
                                              const AccelTaskOptions& options) {
  std::string why;
  if (!options.is_valid(&why)) return make_error(ErrorCode::kInvalidArgument, why);
  SensorResult res;
  std::vector<Vec3> logged, raw;
  for (FeaturePoint& fp : points) {
    logged.push_back(fp.mean);
    if (options.decalibrate) {
      const Mat3 Minv = options.decalibrate->forward.M.inverse();
      fp.mean = options.decalibrate->to_raw(fp.mean);
      fp.cov = Minv * fp.cov * Minv.transpose();
    }
    raw.push_back(fp.mean);
  }
  if (auto fz = check_frozen(raw, "accelerometer", &res.warnings); !fz) return fz.error();
  FitInput in;
  in.model = options.model;
  in.solver = options.solver;
  in.points = raw;
  bool all_cov = !points.empty();
  for (const FeaturePoint& fp : points) all_cov = all_cov && fp.has_cov();
  if (all_cov)
    for (const FeaturePoint& fp : points) in.cov.push_back(fp.cov);
  for (const FeaturePoint& fp : points) in.t_us.push_back(fp.t_begin_us);
  in.target = options.gravity_mps2;
  in.initial = options.initial;
  in.solver_options = options.solver_options;
  in.course_bias = 0.1;
  in.si_reference = kStandardGravity_mps2;
  in.check_orientations = true;
  auto f = fit(registry, in);
  if (!f) return f.error();
  res.summary = f->summary;
  res.distinct_orientations = f->distinct;
  res.warnings.insert(res.warnings.end(), f->notes.begin(), f->notes.end());
  res.calibration = make_calibration(*f, SensorId{SensorKind::kAccel, 0}, options.solver,
                                     options.raw_unit, "m/s^2");
  res.target = Target{options.gravity_mps2, "m/s^2",
                      !options.target_source.empty()                ? options.target_source
                      : options.gravity_mps2 == kStandardGravity_mps2 ? "default"
                                                                      : "user",
                      0};
  const Affine& a = res.calibration.affine;
  res.before = residual_stats(raw, Affine{}, options.gravity_mps2);
  res.after = residual_stats(raw, a, options.gravity_mps2);
  if (options.decalibrate) res.autopilot = residual_stats(logged, Affine{}, options.gravity_mps2);
  std::vector<double> w(points.size(), 1.0);
  for (const DownWeighted& d : res.summary.down_weighted) w[d.index] = d.weight;
  for (std::size_t i = 0; i < points.size(); ++i) {
    PointReport pr;
    pr.point = points[i];
    pr.calibrated = a.apply(raw[i]);
    pr.point.label = label_pose(pr.calibrated);
    pr.residual_before = raw[i].norm() - options.gravity_mps2;
    pr.residual_after = pr.calibrated.norm() - options.gravity_mps2;
    pr.residual_autopilot = logged[i].norm() - options.gravity_mps2;
    pitch_roll_deg(pr.calibrated, &pr.pitch_deg, &pr.roll_deg);
    pr.weight = w[i];
    res.points.push_back(pr);
    if (pr.point.label != "other" &&
        std::find(res.poses_covered.begin(), res.poses_covered.end(), pr.point.label) == res.poses_covered.end()) {
      res.poses_covered.push_back(pr.point.label);
    }
  }
  res.samples_used = 0;
  for (const FeaturePoint& fp : points) res.samples_used += fp.count;
  if (res.samples_used == 0) res.samples_used = points.size();
  return res;
}

namespace {

// `in`, or (only when it holds impossible readings) a filtered copy in *store; the removal is
// recorded in *rejected.
std::span<const Sample> without_impossible(std::span<const Sample> in, SensorKind kind, std::string_view unit,
                                           std::vector<Sample>* store, std::vector<RejectedReadings>* rejected) {
  const double limit = impossible_limit(kind, effective_unit(in, kind, unit));
  const bool any = std::any_of(in.begin(), in.end(), [&](const Sample& s) { return is_impossible(s.value, limit); });
  if (!any) return in;
  store->assign(in.begin(), in.end());
  rejected->push_back(reject_impossible_readings(store, kind, unit));
  return *store;
}

// An error of a stream that had impossible readings names them: they may be why.
Error with_rejected(Error e, const std::vector<RejectedReadings>& rejected) {
  for (const RejectedReadings& r : rejected) e.message += "; " + r.message();
  return e;
}

}  // namespace

Expected<AccelFeatures> accel_features(std::span<const Sample> accel, std::span<const Sample> gyro, const StaticOptions& options) {
  if (accel.empty()) return make_error(ErrorCode::kInsufficientData, "no accelerometer samples");
  {
    std::vector<Vec3> v;
    v.reserve(accel.size());
    for (const Sample& s : accel) v.push_back(s.value);
    std::vector<std::string> ignore;
    if (auto fz = check_frozen(v, "accelerometer", &ignore); !fz) return fz.error();
  }
  AccelFeatures f;
  f.detection = detect_static(accel, gyro, options);
  const StaticDetection& det = f.detection;
  if (det.intervals.empty()) {
    return make_error(ErrorCode::kInsufficientData,
                      fmt::format("no still periods found in {} accelerometer samples ({} too short, {} rotating, {} turning by "
                                  "gyro); hold the board still for at least {} s in each pose",
                                  accel.size(), det.rejected_short, det.rejected_drift, det.rejected_gyro, options.min_hold_s));
  }
  f.points = make_feature_points(accel, det.intervals);
  return f;
}

Expected<SensorResult> fit_accel_features(const Registry& registry, AccelFeatures features, const AccelTaskOptions& options) {
  const std::size_t holds = features.detection.intervals.size();
  auto res = calibrate_accel_points(registry, std::move(features.points), options);
  if (!res) {
    Error e = res.error();
    e.message += " (" + std::to_string(holds) + " still periods detected)";
    return e;
  }
  res->detection = std::move(features.detection);
  return res;
}

Expected<SensorResult> calibrate_accel(const Registry& registry, std::span<const Sample> accel_in,
                                       std::span<const Sample> gyro_in, const AccelTaskOptions& options) {
  std::string why;
  if (!options.is_valid(&why)) return make_error(ErrorCode::kInvalidArgument, why);
  // A 1e308 between two holds would break both and move the noise floor: out before detection.
  std::vector<RejectedReadings> rejected;
  std::vector<Sample> accel_store, gyro_store;
  const std::span<const Sample> accel = without_impossible(accel_in, SensorKind::kAccel, options.raw_unit, &accel_store, &rejected);
  const std::span<const Sample> gyro = without_impossible(gyro_in, SensorKind::kGyro, options.gyro_unit, &gyro_store, &rejected);
  auto features = accel_features(accel, gyro, options.static_options);
  if (!features) return with_rejected(features.error(), rejected);
  auto res = fit_accel_features(registry, std::move(*features), options);
  if (!res) return with_rejected(res.error(), rejected);
  for (const RejectedReadings& r : rejected) res->warnings.push_back(r.message());
  res->rejected = std::move(rejected);
  return res;
}

Expected<SensorResult> calibrate_mag_vectors(const Registry& registry, std::span<const Vec3> mag,
                                             const MagTaskOptions& options) {
  std::string why;
  if (!options.is_valid(&why)) return make_error(ErrorCode::kInvalidArgument, why);
  SensorResult res;
  const unsigned threads = std::max(1u, options.solver_options.threads);
  std::vector<Vec3> finite;
  {
    const double limit = impossible_limit(SensorKind::kMag, effective_unit(mag, SensorKind::kMag, options.raw_unit));
    if (std::any_of(mag.begin(), mag.end(), [&](const Vec3& x) { return is_impossible(x, limit); })) {
      finite.assign(mag.begin(), mag.end());
      res.rejected.push_back(reject_impossible_readings(&finite, SensorId{SensorKind::kMag, 0}, options.raw_unit));
      res.warnings.push_back(res.rejected.back().message());
      mag = finite;
    }
  }
  if (mag.empty()) return with_rejected(Error{ErrorCode::kInsufficientData, "no magnetometer samples"}, res.rejected);
  std::vector<Vec3> decal;
  if (options.decalibrate) {
    decal.reserve(mag.size());
    for (const Vec3& v : mag) decal.push_back(options.decalibrate->to_raw(v));
  }
  const std::span<const Vec3> raw = options.decalibrate ? std::span<const Vec3>(decal) : mag;
  if (auto fz = check_frozen(raw, "magnetometer", &res.warnings); !fz) return fz.error();
  double norm_sum = 0;
  for (const Vec3& v : raw) norm_sum += v.norm();
  const double mean_norm = norm_sum / static_cast<double>(std::max<std::size_t>(1, raw.size()));
  const bool normalized = !options.field_gauss.has_value();
  const double scale = normalized ? mean_norm : 1.0;  // the course divides by the mean norm
  FitInput in;
  in.model = options.model;
  in.solver = options.solver;
  std::vector<Vec3> scaled;
  if (normalized) {
    // Filled on the solver's threads: most of a 24 MB copy's cost is the kernel faulting its
    // pages in, which each thread then does for its own half.
    detail::reserve_in_huge_pages(&scaled, raw.size());
    scaled.resize(raw.size());  // Eigen's vectors are left uninitialised: no pass of its own
    const double inv = 1.0 / scale;
    detail::parallel_chunks(raw.size(), threads, [&](unsigned, std::size_t lo, std::size_t hi) {
      for (std::size_t i = lo; i < hi; ++i) scaled[i] = raw[i] * inv;
    });
    in.points = scaled;
  } else {
    in.points = raw;
  }
  in.target = normalized ? 1.0 : *options.field_gauss;
  in.initial = options.initial;
  in.solver_options = options.solver_options;
  in.course_bias = 0.01;
  in.si_reference = in.target;
  in.noise_bias_correction = true;
  auto f = fit(registry, in);
  if (!f) {
    if (rank_deficient(f.error())) {
      return make_error(ErrorCode::kInsufficientData,
                        "magnetometer samples cover only part of the sphere, so the fit is not determined (" +
                            f.error().message + "); tumble the board through all orientations");
    }
    return f.error();
  }
  res.summary = f->summary;
  res.warnings.insert(res.warnings.end(), f->notes.begin(), f->notes.end());
  res.calibration = make_calibration(*f, SensorId{SensorKind::kMag, 0}, options.solver, options.raw_unit,
                                     normalized ? "normalized" : "gauss");
  res.calibration.normalized = normalized;
  res.calibration.normalization = scale;
  // Back to raw units: M_n (x/s + b_n) = (M_n/s)(x + s b_n).
  res.calibration.affine.M /= scale;
  res.calibration.affine.b *= scale;
  res.target = normalized ? Target{1.0, "normalized", "normalized", mean_norm}
                          : Target{*options.field_gauss, "gauss",
                                   options.target_source.empty() ? "user" : options.target_source, mean_norm};
  const Affine& a = res.calibration.affine;
  Affine before;
  before.M /= scale;
  res.before = residual_stats(raw, before, in.target, threads);
  res.after = residual_stats(raw, a, in.target, threads);
  if (options.decalibrate) res.autopilot = residual_stats(mag, before, in.target, threads);
  res.samples_used = raw.size();

  // Coverage: a fit on a cap of the sphere is refused, not returned. (A strided subsample
  // of at most 100000 directions measures the spread as well as all of them.)
  detail::SpreadSum spread_sum;
  const std::size_t stride = detail::subsample_stride(raw.size(), 100000);
  for (std::size_t i = 0; i < raw.size(); i += stride) spread_sum.add(a.apply(raw[i]));
  const detail::DirectionSpread spread = spread_sum.spread();
  std::vector<Vec3> dirs;
  for (std::size_t i = 0; i < raw.size(); i += std::max<std::size_t>(1, raw.size() / 2000)) dirs.push_back(a.apply(raw[i]));
  res.distinct_orientations = count_distinct_directions(dirs, 15.0);
  double sigma_b = 0;
  for (int k = 0; k < static_cast<int>(res.calibration.param_names.size()); ++k) {
    if (res.calibration.param_names[k][0] == 'b') sigma_b = std::max(sigma_b, res.calibration.sigma[k]);
  }
  const double rel_sigma_b = sigma_b / (normalized ? 1.0 : in.target);
  if (spread.is_cap() || rel_sigma_b > 0.05) {
    return make_error(ErrorCode::kInsufficientData,
                      fmt::format("magnetometer samples cover only part of the sphere (mean direction length {:.3g}, smallest "
                                  "spread {:.3g}, offset 1-sigma {:.3g} % of the field); tumble the board through all orientations",
                                  spread.mean_length, spread.min_spread, 100 * rel_sigma_b));
  }
  return res;
}

Expected<SensorResult> calibrate_mag(const Registry& registry, std::span<const Sample> mag_in,
                                     const MagTaskOptions& options) {
  std::vector<RejectedReadings> rejected;
  std::vector<Sample> store;
  const std::span<const Sample> mag = without_impossible(mag_in, SensorKind::kMag, options.raw_unit, &store, &rejected);
  std::vector<Vec3> v;
  detail::reserve_in_huge_pages(&v, mag.size());
  v.resize(mag.size());  // uninitialised (Eigen): filled below on the solver's threads, as the fit's copy
  detail::parallel_chunks(mag.size(), std::max(1u, options.solver_options.threads), [&](unsigned, std::size_t lo, std::size_t hi) {
    for (std::size_t i = lo; i < hi; ++i) v[i] = mag[i].value;
  });
  if (v.empty()) return with_rejected(Error{ErrorCode::kInsufficientData, "no magnetometer samples"}, rejected);
  auto res = calibrate_mag_vectors(registry, v, options);
  if (!res) return with_rejected(res.error(), rejected);
  res->calibration.sensor = mag.front().id;
  for (const RejectedReadings& r : rejected) res->warnings.push_back(r.message());
  res->rejected = std::move(rejected);
  return res;
}

}  // namespace imucal
