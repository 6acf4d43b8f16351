// The flight (vector) fit of a magnetometer: Ceres with a Huber loss over every kept sample,
// the lag by a 1-D search (refit per lag, least cost), and the terms the flight determines from
// the eigen-directions of the information matrix; the others are held at identity/zero (the
// log's own calibration once decalibrated) and named.

#include <algorithm>
#include <array>
#include <cmath>
#include <ceres/ceres.h>
#include <Eigen/Eigenvalues>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "fit/flight_mag_data.hpp"

namespace imucal {

namespace {

using detail::FlightPoint;
constexpr int kParams = 12;  // b(3), s_xx s_yy s_zz s_xy s_xz s_yz, k(3)
using Params = std::array<double, kParams>;
using Mask = std::array<bool, kParams>;  // true: free
const std::array<const char*, kParams> kNames = {"b_x", "b_y", "b_z", "s_xx", "s_yy", "s_zz", "s_xy", "s_xz", "s_yz", "k_x", "k_y", "k_z"};

// Solved in the raw frame, raw = M⁻¹·(expected − k·current) − b, because the magnetometer's
// noise is in raw: a fit of M·(raw + b) to the expected field would take noisy readings as exact
// and shrink the scale along an axis with little swing (errors in variables).
template <class T>
void predict_raw(const T* p, const FlightPoint& f, T* raw) {
  const T e[3] = {T(f.expected.x()) - p[9] * T(f.current_a), T(f.expected.y()) - p[10] * T(f.current_a),
                  T(f.expected.z()) - p[11] * T(f.current_a)};
  const T a = T(1) + p[3], d = T(1) + p[4], g = T(1) + p[5], b = p[6], c = p[7], h = p[8];
  // The inverse of the symmetric [[a b c] [b d h] [c h g]] by its cofactors.
  const T c00 = d * g - h * h, c01 = c * h - b * g, c02 = b * h - c * d, c11 = a * g - c * c, c12 = b * c - a * h, c22 = a * d - b * b;
  const T det = a * c00 + b * c01 + c * c02;
  const T inv[3][3] = {{c00, c01, c02}, {c01, c11, c12}, {c02, c12, c22}};
  for (int r = 0; r < 3; ++r) raw[r] = (inv[r][0] * e[0] + inv[r][1] * e[1] + inv[r][2] * e[2]) / det - p[r];
}

struct Residual {
  const FlightPoint* f;
  template <class T>
  bool operator()(const T* p, T* r) const {
    T raw[3];
    predict_raw(p, *f, raw);
    for (int i = 0; i < 3; ++i) r[i] = raw[i] - T(f->raw[i]);
    return true;
  }
};

Mat3 sym(double xx, double yy, double zz, double xy, double xz, double yz) {
  Mat3 m;
  m << xx, xy, xz, xy, yy, yz, xz, yz, zz;
  return m;
}
Mat3 m_of(const double* p) { return Mat3::Identity() + sym(p[3], p[4], p[5], p[6], p[7], p[8]); }

Vec3 residual(const double* p, const FlightPoint& f) {
  double raw[3];
  predict_raw(p, f, raw);
  return Vec3(raw[0], raw[1], raw[2]) - f.raw;
}

struct Fit {
  Params p{};
  double cost = 0;  // mean robust cost per sample
  int iterations = 0;
  bool converged = false;
};

Fit solve(const std::vector<FlightPoint>& pts, const Mask& free, double huber, Params start) {
  ceres::Problem::Options po;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  ceres::HuberLoss loss(huber);
  for (const FlightPoint& f : pts)
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<Residual, 3, kParams>(new Residual{&f}), &loss, start.data());
  std::vector<int> held;
  for (int i = 0; i < kParams; ++i)
    if (!free[static_cast<std::size_t>(i)]) held.push_back(i), start[static_cast<std::size_t>(i)] = 0;
  if (!held.empty()) problem.SetManifold(start.data(), new ceres::SubsetManifold(kParams, held));
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = 50;
  // Offsets and the soft iron along z trade against each other: run to the minimum.
  so.function_tolerance = 1e-12, so.gradient_tolerance = 1e-14, so.parameter_tolerance = 1e-12;
  so.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  return {start, summary.final_cost / static_cast<double>(std::max<std::size_t>(pts.size(), 1)),
          static_cast<int>(summary.iterations.size()), summary.termination_type == ceres::CONVERGENCE};
}

// Huber-weighted JᵀJ over all 12 parameters, and the residual variance per component.
std::pair<Eigen::MatrixXd, double> information(const std::vector<FlightPoint>& pts, const Params& p, double huber, int n_free) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(kParams, kParams);
  double ss = 0;
  for (const FlightPoint& f : pts) {
    const Vec3 r = residual(p.data(), f);
    const double w = r.norm() <= huber ? 1.0 : huber / r.norm();
    Eigen::Matrix<double, 3, kParams> J;
    for (int j = 0; j < kParams; ++j) {  // central differences: the model is smooth and cheap
      Params hi = p, lo = p;
      hi[static_cast<std::size_t>(j)] += 1e-6, lo[static_cast<std::size_t>(j)] -= 1e-6;
      J.col(j) = (residual(hi.data(), f) - residual(lo.data(), f)) / 2e-6;
    }
    A += w * J.transpose() * J;
    ss += w * r.squaredNorm();
  }
  const double dof = std::max(1.0, 3.0 * static_cast<double>(pts.size()) - n_free);
  return {A, ss / dof};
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

// The lag of least cost: a grid over ±max_lag_s, then a parabola through the best and its
// neighbours.
double search_lag(const FlightMagInput& in, const detail::AttitudeTrack& track, const std::vector<std::size_t>& idx,
                  const Mask& free, const Params& start, const FlightMagOptions& o) {
  std::vector<std::size_t> few = idx;
  if (few.size() > 4000) {
    std::vector<std::size_t> t;
    for (std::size_t k = 0; k < 4000; ++k) t.push_back(idx[k * idx.size() / 4000]);
    few = std::move(t);
  }
  std::vector<double> lags, costs;
  const int n = static_cast<int>(std::floor(o.max_lag_s / o.lag_step_s));
  for (int i = -n; i <= n; ++i) {
    const double lag = i * o.lag_step_s;
    lags.push_back(lag);
    costs.push_back(solve(detail::flight_points(in, track, few, lag), free, o.huber_gauss, start).cost);
  }
  const std::size_t k = static_cast<std::size_t>(std::min_element(costs.begin(), costs.end()) - costs.begin());
  if (k == 0 || k + 1 == costs.size()) return lags[k];
  const double c0 = costs[k - 1], c1 = costs[k], c2 = costs[k + 1];
  const double den = c0 - 2 * c1 + c2;
  return den > 0 ? lags[k] + 0.5 * o.lag_step_s * (c0 - c2) / den : lags[k];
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

}  // namespace

Expected<FlightMagResult> calibrate_mag_flight(const FlightMagInput& given, const FlightMagOptions& given_options) {
  FlightMagResult r;
  // Without current the throttle takes its place (the same linear term, its own tolerance).
  FlightMagInput in = given;
  FlightMagOptions o = given_options;
  std::vector<CurrentSample> throttle_as_u;
  if (in.current.empty() && !in.throttle.empty()) {
    for (const ThrottleSample& t : in.throttle)
      if (std::isfinite(t.throttle)) throttle_as_u.push_back({t.t_us, t.throttle});
    in.current = throttle_as_u;
    o.tol_current_gauss_per_a = o.tol_throttle_gauss;
    r.interference_source = "throttle";
  } else if (!in.current.empty()) {
    r.interference_source = "current";
  }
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
  if (!r.has_current) r.interference_source.clear();
  Mask free;
  free.fill(true);
  if (!r.has_current) free[9] = free[10] = free[11] = false;
  std::vector<FlightPoint> pts = detail::flight_points(in, track, idx, 0.0);
  Fit fit = solve(pts, free, o.huber_gauss, Params{});
  const auto [A0, var0] = information(pts, fit.p, o.huber_gauss, 12);
  Mask held = determine(A0, var0, free, o);
  if (o.fit_lag) {
    r.lag_s = search_lag(in, track, idx, held, fit.p, o);
    pts = detail::flight_points(in, track, idx, r.lag_s);
  }
  fit = solve(pts, held, o.huber_gauss, fit.p);
  // The lag and the holds move the solution a little: the holds once more at the final point.
  auto [A, var] = information(pts, fit.p, o.huber_gauss, static_cast<int>(std::count(held.begin(), held.end(), true)));
  if (Mask again = determine(A, var, held, o); again != held) {
    held = again;
    fit = solve(pts, held, o.huber_gauss, fit.p);
  }
  fill(pts, fit, held, o, &r);
  if (!r.undetermined.empty())
    r.warnings.push_back(fmt::format("the flight does not determine {}; held at the log's own calibration", fmt::join(r.undetermined, ", ")));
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
    for (std::size_t j = 0; j < given.size(); ++j) u[j].assign(given[j].current.begin(), given[j].current.end());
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
  Fit fit = solve(pts, free, o.huber_gauss, Params{});
  const auto [A0, var0] = information(pts, fit.p, o.huber_gauss, 12);
  Mask held = determine(A0, var0, free, o);
  fit = solve(pts, held, o.huber_gauss, fit.p);
  auto [A, var] = information(pts, fit.p, o.huber_gauss, static_cast<int>(std::count(held.begin(), held.end(), true)));
  if (Mask again = determine(A, var, held, o); again != held) {
    held = again;
    fit = solve(pts, held, o.huber_gauss, fit.p);
  }
  r.lag_s = lags_s[0];
  fill(pts, fit, held, o, &r);
  if (!r.undetermined.empty())
    r.warnings.push_back(fmt::format("the flights together do not determine {}; held at the log's own calibration", fmt::join(r.undetermined, ", ")));
  return r;
}

}  // namespace imucal
