// The flight (vector) fit of a magnetometer: a Huber fit over every kept sample (Ceres on
// reweighted moments, fit/flight_mag_solve.hpp), the lag by a 1-D search (refit per lag, least
// cost), and the terms the flight determines from the eigen-directions of the information
// matrix; the others are held at the log's own calibration (or identity/zero) and named.

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <Eigen/Eigenvalues>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "detail/parallel.hpp"
#include "fit/flight_mag_data.hpp"
#include "fit/flight_mag_solve.hpp"

namespace imucal {

namespace {

using detail::FlightPoint;
constexpr int kParams = detail::kFlightParams;  // b(3), s_xx s_yy s_zz s_xy s_xz s_yz, k(3)
using Params = detail::FlightParams;
using Mask = detail::FlightMask;  // true: free
const std::array<const char*, kParams> kNames = {"b_x", "b_y", "b_z", "s_xx", "s_yy", "s_zz", "s_xy", "s_xz", "s_yz", "k_x", "k_y", "k_z"};

Mat3 sym(double xx, double yy, double zz, double xy, double xz, double yz) {
  Mat3 m;
  m << xx, xy, xz, xy, yy, yz, xz, yz, zz;
  return m;
}
Mat3 m_of(const double* p) { return Mat3::Identity() + sym(p[3], p[4], p[5], p[6], p[7], p[8]); }

// Solved in the raw frame, raw = M⁻¹·(expected − k·current) − b, because the magnetometer's
// noise is in raw: a fit of M·(raw + b) to the expected field would take noisy readings as exact
// and shrink the scale along an axis with little swing (errors in variables). The held terms
// stay at `start`'s values (the log's calibration).
using Fit = detail::FlightFit;
Fit solve(const std::vector<FlightPoint>& pts, const Mask& free, double huber, const Params& start,
          const detail::FlightPrior* prior = nullptr) {
  return detail::solve_flight_huber(pts, free, huber, start, prior);
}

// The fits with every term free (before the holds are known) pull weakly to the start: σ a
// thousand tolerances in units of the Huber scale, so a term the flight sees moves freely (its
// σ is below its tolerance) and one it does not see stays put instead of running off along a
// flat valley to absurd values (a vehicle standing still: soft iron 97, offsets 8 gauss).
detail::FlightPrior weak_prior(const Params& start, const FlightMagOptions& o, double tol_load) {
  detail::FlightPrior pr;
  pr.start = start;
  for (std::size_t i = 0; i < kParams; ++i) {
    const double tol = i < 3 ? o.tol_offset_gauss : i < 9 ? o.tol_soft : tol_load;
    pr.inv_sigma[i] = o.huber_gauss / (1000 * tol);
  }
  return pr;
}

// Huber-weighted JᵀJ over all 12 parameters, and the residual variance per component.
std::pair<Eigen::MatrixXd, double> information(const std::vector<FlightPoint>& pts, const Params& p, double huber, int n_free) {
  const detail::FlightInformation fi = detail::flight_information(pts, p, huber);
  const double dof = std::max(1.0, 3.0 * static_cast<double>(pts.size()) - n_free);
  return {Eigen::MatrixXd(fi.jtj), fi.weighted_ss / dof};
}

// Holds terms until every direction of the (tolerance-scaled) information matrix has 1σ under
// one tolerance: in the weakest direction, the soft-iron or interference term taking most part
// (offsets only when nothing else takes part: a sensor always has them).
Mask determine(const Eigen::MatrixXd& A, double var, Mask free, const FlightMagOptions& o) {
  Eigen::VectorXd tol(kParams);
  for (int i = 0; i < kParams; ++i) tol[i] = i < 3 ? o.tol_offset_gauss : i < 9 ? o.tol_soft : o.tol_current_gauss_per_a;
  for (int round = 0; round < kParams; ++round) {
    std::vector<int> ix;
    for (int i = 0; i < kParams; ++i)
      if (free[static_cast<std::size_t>(i)]) ix.push_back(i);
    if (ix.empty()) break;
    const int n = static_cast<int>(ix.size());
    Eigen::MatrixXd S(n, n);
    for (int a = 0; a < n; ++a)
      for (int b = 0; b < n; ++b) S(a, b) = A(ix[a], ix[b]) * tol[ix[a]] * tol[ix[b]] / var;
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(S);
    const double lambda = es.eigenvalues()[0];
    if (lambda >= 1.0) break;
    const Eigen::VectorXd v = es.eigenvectors().col(0);
    int pick = -1;
    for (int pass = 0; pass < 2 && pick < 0; ++pass)
      for (int a = 0; a < n; ++a)
        if ((pass == 1 || ix[a] >= 3) && v[a] * v[a] > 0.05 && (pick < 0 || std::abs(v[a]) > std::abs(v[pick]))) pick = a;
    if (pick < 0) pick = static_cast<int>(std::max_element(v.data(), v.data() + n, [](double x, double y) { return std::abs(x) < std::abs(y); }) - v.data());
    free[static_cast<std::size_t>(ix[pick])] = false;
  }
  return free;
}

// The lag of least cost: a grid over ±max_lag_s at three steps, then the steps around its best,
// then a parabola through the best and its neighbours; the solves of a round run in parallel.
double search_lag(const FlightMagInput& in, const detail::AttitudeTrack& track, const std::vector<std::size_t>& idx,
                  const Mask& free, const Params& start, const FlightMagOptions& o) {
  std::vector<std::size_t> few = idx;
  if (few.size() > 4000) {
    std::vector<std::size_t> t;
    for (std::size_t k = 0; k < 4000; ++k) t.push_back(idx[k * idx.size() / 4000]);
    few = std::move(t);
  }
  const int n = static_cast<int>(std::floor(o.max_lag_s / o.lag_step_s));
  std::map<int, double> cost;  // by lag in steps
  auto evaluate = [&](std::vector<int> steps) {
    std::erase_if(steps, [&](int i) { return i < -n || i > n || cost.count(i); });
    std::vector<double> lags(steps.size()), c(steps.size());
    for (std::size_t k = 0; k < steps.size(); ++k) lags[k] = steps[k] * o.lag_step_s;
    const std::vector<std::vector<FlightPoint>> pts = detail::flight_points_at_lags(in, track, few, lags);
    detail::parallel_tasks(steps.size(), o.threads, [&](std::size_t k) { c[k] = solve(pts[k], free, o.huber_gauss, start).cost; });
    for (std::size_t k = 0; k < steps.size(); ++k) cost[steps[k]] = c[k];
  };
  std::vector<int> coarse;
  for (int i = -n; i <= n; ++i)
    if (i % 3 == 0 || i == -n || i == n) coarse.push_back(i);
  evaluate(coarse);
  auto best = [&] { return std::min_element(cost.begin(), cost.end(), [](auto& a, auto& b) { return a.second < b.second; })->first; };
  const int kc = best();
  evaluate({kc - 2, kc - 1, kc + 1, kc + 2});
  const int k = best();
  if (!cost.count(k - 1) || !cost.count(k + 1)) return k * o.lag_step_s;  // the search's edge
  const double c0 = cost[k - 1], c1 = cost[k], c2 = cost[k + 1];
  const double den = c0 - 2 * c1 + c2;
  return den > 0 ? (k + 0.5 * (c0 - c2) / den) * o.lag_step_s : k * o.lag_step_s;
}

// Covariance of the free parameters (zero rows and columns for the held ones).
Eigen::MatrixXd covariance(const std::vector<FlightPoint>& pts, const Params& p, const Mask& free, double huber) {
  const int n_free = static_cast<int>(std::count(free.begin(), free.end(), true));
  auto [A, var] = information(pts, p, huber, n_free);
  std::vector<int> ix;
  for (int i = 0; i < kParams; ++i)
    if (free[static_cast<std::size_t>(i)]) ix.push_back(i);
  Eigen::MatrixXd Af(ix.size(), ix.size());
  for (std::size_t a = 0; a < ix.size(); ++a)
    for (std::size_t b = 0; b < ix.size(); ++b) Af(a, b) = A(ix[a], ix[b]);
  const Eigen::MatrixXd cf = Af.ldlt().solve(Eigen::MatrixXd::Identity(Af.rows(), Af.cols())) * var;
  Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(kParams, kParams);
  for (std::size_t a = 0; a < ix.size(); ++a)
    for (std::size_t b = 0; b < ix.size(); ++b) cov(ix[a], ix[b]) = cf(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b));
  return cov;
}

void fill(const std::vector<FlightPoint>& pts, const Fit& fit, const Mask& free, const FlightMagOptions& o, FlightMagResult* r) {
  const Params& p = fit.p;
  const Eigen::MatrixXd cov = covariance(pts, p, free, o.huber_gauss);
  const Mat3 M = m_of(p.data());
  const int used = r->has_current ? kParams : 9;
  for (int i = 0; i < used; ++i) {
    const auto u = static_cast<std::size_t>(i);
    r->param_names.push_back(kNames[u]);
    r->params.push_back(p[u]);
    r->sigma.push_back(free[u] ? std::sqrt(std::max(0.0, cov(i, i))) : 0.0);
    (free[u] ? r->determined : r->undetermined).push_back(kNames[u]);
  }
  r->affine.M = M;
  r->affine.b = Vec3(p[0], p[1], p[2]);
  r->per_unit_gauss = Vec3(p[9], p[10], p[11]);
  double before = 0, after = 0;
  for (const FlightPoint& f : pts) {
    before += (f.raw - f.expected).squaredNorm();
    after += (r->affine.apply(f.raw) + r->per_unit_gauss * f.current_a - f.expected).squaredNorm();
  }
  r->rms_before_gauss = std::sqrt(before / static_cast<double>(pts.size()));
  r->rms_after_gauss = std::sqrt(after / static_cast<double>(pts.size()));
  r->samples_used = pts.size();
  r->iterations = fit.iterations;
  r->converged = fit.converged;
}

// The log's calibration as parameters in the readings' axes (held terms stay there); zero
// (identity) without one or when, its rotation taken out, M is not a symmetric soft iron.
Params log_params(const FlightMagInput& in, const std::string& source, bool* held_at_log) {
  Params p{};
  *held_at_log = false;
  if (!in.log_calibration) return p;
  const bool turned = in.body_from_raw != Mat3::Identity();
  const Mat3 Mr = turned ? Mat3(in.body_from_raw.transpose() * in.log_calibration->M) : in.log_calibration->M;
  // Symmetric to 1e-6 (a trim below raw_frame's threshold may remain), held at its symmetric part.
  if (!Mr.allFinite() || (Mr - Mr.transpose()).norm() > 1e-6 * Mr.norm() || (Mr - Mat3::Identity()).norm() > 0.5) return p;
  // (the trim's cos leaves 1 − 1e-16 on the diagonal: a soft iron of exactly none)
  const Mat3 M = Mat3::Identity() + Mat3((Mr + Mr.transpose()) / 2 - Mat3::Identity()).unaryExpr([](double v) { return std::abs(v) < 1e-12 ? 0.0 : v; });
  const Vec3& b = in.log_calibration->b;
  p = {b.x(), b.y(), b.z(), M(0, 0) - 1, M(1, 1) - 1, M(2, 2) - 1, M(0, 1), M(0, 2), M(1, 2), 0, 0, 0};
  const Vec3 k = turned ? Vec3(in.body_from_raw.transpose() * in.log_per_unit) : in.log_per_unit;
  if (!source.empty() && source == in.log_per_unit_source)
    for (int i = 0; i < 3; ++i) p[static_cast<std::size_t>(9 + i)] = k[i];
  *held_at_log = true;
  return p;
}

std::vector<std::size_t> evenly(const std::vector<std::size_t>& idx, std::size_t n) {
  if (idx.size() <= n) return idx;
  std::vector<std::size_t> out;
  for (std::size_t k = 0; k < n; ++k) out.push_back(idx[k * idx.size() / n]);
  return out;
}

}  // namespace

Expected<FlightMagResult> calibrate_mag_flight(const FlightMagInput& given, const FlightMagOptions& given_options) {
  FlightMagResult r;
  // The interference follows the current, or the throttle when no current varies (the same
  // linear term, its own tolerance).
  FlightMagInput in = given;
  FlightMagOptions o = given_options;
  const std::vector<CurrentSample> u = interference_input(given.current, given.throttle, &r.interference_source);
  in.current = u;
  if (r.interference_source == "throttle") o.tol_current_gauss_per_a = o.tol_throttle_gauss;
  const detail::AttitudeTrack track(in.attitude);
  if (track.empty()) return make_error(ErrorCode::kInsufficientData, "flight calibration needs the log's attitude (none logged)");
  if (!in.field_ned_gauss.allFinite() || in.field_ned_gauss.norm() < 0.05)
    return make_error(ErrorCode::kInsufficientData, "flight calibration needs the expected field vector (no position for the WMM)");
  const std::vector<std::size_t> idx = detail::flight_selection(in, track, o, &r);
  if (idx.size() < 100)
    return make_error(ErrorCode::kInsufficientData,
                      fmt::format("flight calibration: {} magnetometer samples with attitude and slow rotation (need 100; {} taken "
                                  "while turning faster than {:.2f} rad/s, {} outside the attitude's time)",
                                  idx.size(), r.dropped_fast, o.max_rate_rad_s, r.dropped_no_attitude));
  r.has_current = !in.current.empty();
  Mask free;
  free.fill(true);
  if (!r.has_current) free[9] = free[10] = free[11] = false;
  const Params start = log_params(in, r.interference_source, &r.held_at_log);
  // The first fit, which only says what the flight determines, on a subsample; the information
  // on every kept sample.
  const detail::FlightPrior prior = weak_prior(start, o, o.tol_current_gauss_per_a);
  Fit fit = solve(detail::flight_points(in, track, evenly(idx, 4000), 0.0), free, o.huber_gauss, start, &prior);
  std::vector<FlightPoint> pts = detail::flight_points(in, track, idx, 0.0);
  const auto [A0, var0] = information(pts, fit.p, o.huber_gauss, 12);
  Mask held = determine(A0, var0, free, o);
  for (std::size_t i = 0; i < kParams; ++i)
    if (!held[i]) fit.p[i] = start[i];
  if (o.fit_lag) {
    r.lag_s = search_lag(in, track, idx, held, fit.p, o);
    pts = detail::flight_points(in, track, idx, r.lag_s);
    if (std::abs(r.lag_s) >= o.max_lag_s - 1e-9)
      r.warnings.push_back(fmt::format("the lag search ended at its edge ({:+.2f} s): the attitude and the magnetometer do not agree at any "
                                       "lag within ±{:.2f} s (the wrong attitude source or position?); the result is doubtful",
                                       r.lag_s, o.max_lag_s));
  }
  fit = solve(pts, held, o.huber_gauss, fit.p);
  // The lag and the holds move the solution a little: the holds once more at the final point.
  auto [A, var] = information(pts, fit.p, o.huber_gauss, static_cast<int>(std::count(held.begin(), held.end(), true)));
  if (Mask again = determine(A, var, held, o); again != held) {
    held = again;
    for (std::size_t i = 0; i < kParams; ++i)
      if (!held[i]) fit.p[i] = start[i];
    fit = solve(pts, held, o.huber_gauss, fit.p);
  }
  fill(pts, fit, held, o, &r);
  r.cost_history = fit.cost_history;
  if (!r.undetermined.empty())
    r.warnings.push_back(fmt::format("the flight does not determine {}; held at {}", fmt::join(r.undetermined, ", "),
                                     r.held_at_log ? "the log's own calibration" : "no correction (identity, zero: the log has none the model can hold)"));
  return r;
}

// The tail of calibrate_mag_flight on the points of every flight, each at its own lag.
Expected<FlightMagResult> calibrate_mag_flights(std::span<const FlightMagInput> given, std::span<const double> lags_s,
                                                const FlightMagOptions& given_options) {
  if (given.empty() || given.size() != lags_s.size())
    return make_error(ErrorCode::kInvalidArgument, "pooled flight calibration: one lag per flight, and at least one flight");
  FlightMagResult r;
  FlightMagOptions o = given_options;
  bool all_current = true, all_throttle = true;
  for (const FlightMagInput& in : given) all_current = all_current && !in.current.empty(), all_throttle = all_throttle && !in.throttle.empty();
  // One k for all: every flight must carry the same kind of u (amperes and throttle differ).
  std::vector<std::vector<CurrentSample>> u(given.size());
  if (!all_current && all_throttle) {
    for (std::size_t j = 0; j < given.size(); ++j)
      for (const ThrottleSample& t : given[j].throttle)
        if (std::isfinite(t.throttle)) u[j].push_back({t.t_us, t.throttle});
    o.tol_current_gauss_per_a = o.tol_throttle_gauss;
  } else if (all_current) {
    for (std::size_t j = 0; j < given.size(); ++j)
      for (const CurrentSample& c : given[j].current)
        if (std::isfinite(c.current_a)) u[j].push_back(c);
  } else {
    r.warnings.push_back("some flight logs neither current nor throttle: the pooled fit has no interference term");
  }
  r.has_current = all_current || all_throttle;
  r.interference_source = all_current ? "current" : all_throttle ? "throttle" : "";
  std::vector<FlightPoint> pts;
  for (std::size_t j = 0; j < given.size(); ++j) {
    FlightMagInput in = given[j];
    in.current = u[j];
    const detail::AttitudeTrack track(in.attitude);
    if (track.empty()) return make_error(ErrorCode::kInsufficientData, fmt::format("flight {}: no attitude logged", j + 1));
    if (!in.field_ned_gauss.allFinite() || in.field_ned_gauss.norm() < 0.05)
      return make_error(ErrorCode::kInsufficientData, fmt::format("flight {}: no expected field vector", j + 1));
    FlightMagResult part;
    const std::vector<std::size_t> idx = detail::flight_selection(in, track, o, &part);
    r.dropped_fast += part.dropped_fast, r.dropped_no_attitude += part.dropped_no_attitude;
    const std::vector<FlightPoint> p = detail::flight_points(in, track, idx, lags_s[j]);
    pts.insert(pts.end(), p.begin(), p.end());
  }
  if (pts.size() < 100)
    return make_error(ErrorCode::kInsufficientData, fmt::format("pooled flight calibration: {} samples with attitude and slow rotation (need 100)", pts.size()));
  Mask free;
  free.fill(true);
  if (!r.has_current) free[9] = free[10] = free[11] = false;
  // Held terms stay at the first flight's own calibration (the vehicle's, when the logs agree).
  const Params start = log_params(given[0], r.interference_source, &r.held_at_log);
  const detail::FlightPrior prior = weak_prior(start, o, o.tol_current_gauss_per_a);
  Fit fit = solve(pts, free, o.huber_gauss, start, &prior);
  const auto [A0, var0] = information(pts, fit.p, o.huber_gauss, 12);
  Mask held = determine(A0, var0, free, o);
  for (std::size_t i = 0; i < kParams; ++i)
    if (!held[i]) fit.p[i] = start[i];
  fit = solve(pts, held, o.huber_gauss, fit.p);
  auto [A, var] = information(pts, fit.p, o.huber_gauss, static_cast<int>(std::count(held.begin(), held.end(), true)));
  if (Mask again = determine(A, var, held, o); again != held) {
    held = again;
    for (std::size_t i = 0; i < kParams; ++i)
      if (!held[i]) fit.p[i] = start[i];
    fit = solve(pts, held, o.huber_gauss, fit.p);
  }
  r.lag_s = lags_s[0];
  fill(pts, fit, held, o, &r);
  if (!r.undetermined.empty())
    r.warnings.push_back(fmt::format("the flights together do not determine {}; held at {}", fmt::join(r.undetermined, ", "),
                                     r.held_at_log ? "the first log's own calibration" : "no correction (identity, zero: the first log has none the model can hold)"));
  return r;
}

}  // namespace imucal
