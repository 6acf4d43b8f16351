// The gyroscope from the rotations between holds (imu_tk's method): bias from the holds, then
// T·K by Ceres so that the integrated calibrated rates carry each hold's gravity direction into
// the next one's.
#include "imucal/gyro_calibrate.hpp"

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "detail/gyro_integrate.hpp"
#include "detail/robust_stats.hpp"

namespace imucal {

bool GyroTaskOptions::is_valid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(min_rotation_deg >= 0 && min_rotation_deg < 180)) return fail("min_rotation_deg must be in [0, 180)");
  if (!(max_transition_s > 0 && max_transition_s < 1e6)) return fail("max_transition_s must be positive");
  if (max_iterations < 1 || max_iterations > 100000) return fail("max_iterations must be in [1, 100000]");
  return true;
}

namespace {

constexpr double kDeg = 180.0 / M_PI;

struct Pair {
  StaticInterval from, to;
  Vec3 g_from, g_to;  // gravity directions, accelerometer frame (unit)
  double sigma_rad = 0;
  detail::GyroSegment seg;
  std::int64_t t_from_us = 0, t_to_us = 0;
  double bias_sigma_rps = 0;  // 1σ per axis of the bias removed over this transition (its middle)
  Vec3 bias_sigma_axes = Vec3::Zero();  // the same, per axis (raw units)
};

struct HoldStats {
  Vec3 gyro_mean = Vec3::Zero();
  std::size_t count = 0;
};

// Gyro samples with t in [t0, t1] (time-ordered).
std::pair<std::size_t, std::size_t> gyro_range(std::span<const Sample> gyro, std::int64_t t0, std::int64_t t1) {
  auto by_t = [](const Sample& s, std::int64_t t) { return s.t_us < t; };
  const auto a = std::lower_bound(gyro.begin(), gyro.end(), t0, by_t);
  const auto b = std::lower_bound(a, gyro.end(), t1 + 1, by_t);
  return {static_cast<std::size_t>(a - gyro.begin()), static_cast<std::size_t>(b - gyro.begin())};
}

std::vector<HoldStats> hold_gyro(std::span<const Sample> gyro, std::span<const StaticInterval> holds) {
  std::vector<HoldStats> out;
  for (const StaticInterval& h : holds) {
    const auto [a, b] = gyro_range(gyro, h.t_begin_us, h.t_end_us);
    HoldStats s;
    if (b > a) {
      const Vec3 ref = gyro[a].value;
      for (std::size_t k = a; k < b; ++k) s.gyro_mean += gyro[k].value - ref;
      s.gyro_mean = ref + s.gyro_mean / static_cast<double>(b - a);
    }
    s.count = b - a;
    out.push_back(s);
  }
  return out;
}

// A hold's mean rate is the bias plus the hand's sway in that hold, and the sway of a person
// holding still can repeat with the rhythm of the poses (each hold the same creep), which no
// line through the holds averages out. The accelerometer sees the sway's tilt: the gravity
// direction turns by −(g₀ × g₁) between the hold's first and last parts. That rate, in raw
// units (÷ scale), comes off the mean rate between them; the turn about gravity itself is not
// seen and stays in. Without a scale yet (scale 0), the plain means.
std::vector<HoldStats> hold_gyro_sway_removed(std::span<const Sample> gyro, std::span<const StaticInterval> holds,
                                              std::span<const Sample> accel, const Affine& cal, double scale) {
  std::vector<HoldStats> out = hold_gyro(gyro, holds);
  if (!(scale > 0)) return out;
  for (std::size_t i = 0; i < holds.size(); ++i) {
    const StaticInterval& h = holds[i];
    const std::size_t n = h.last >= h.first ? h.last - h.first + 1 : 0;
    if (n < 20 || h.last >= accel.size()) continue;
    const double dt_s = static_cast<double>(h.t_end_us - h.t_begin_us) * 1e-6 / static_cast<double>(n - 1);
    if (!(dt_s > 0)) continue;
    // Off the ends, as for the hold's direction: the first and last instants of a move.
    const std::size_t trim = std::min(n / 4, static_cast<std::size_t>(std::lround(0.2 / dt_s)));
    const std::size_t w = std::min((n - 2 * trim) / 3, static_cast<std::size_t>(std::lround(0.3 / dt_s)));
    if (w < 5) continue;
    auto window = [&](std::size_t from, Vec3* dir, double* t_s) {
      Vec3 sum = Vec3::Zero();
      double ts = 0;
      for (std::size_t k = from; k < from + w; ++k)
        sum += cal.apply(accel[k].value), ts += static_cast<double>(accel[k].t_us - accel[h.first].t_us) * 1e-6;
      *dir = sum.normalized(), *t_s = ts / static_cast<double>(w);
    };
    Vec3 g0, g1;
    double t0_s, t1_s;
    window(h.first + trim, &g0, &t0_s);
    window(h.last - trim - w + 1, &g1, &t1_s);
    if (!(t1_s > t0_s) || !g0.allFinite() || !g1.allFinite()) continue;
    const Vec3 sway_rps = -g0.cross(g1) / (t1_s - t0_s);
    const std::int64_t a_us = accel[h.first].t_us + static_cast<std::int64_t>(std::llround(t0_s * 1e6));
    const std::int64_t b_us = accel[h.first].t_us + static_cast<std::int64_t>(std::llround(t1_s * 1e6));
    const std::vector<StaticInterval> inner{StaticInterval{h.first, h.last, a_us, b_us}};
    const HoldStats m = hold_gyro(gyro, inner).front();
    if (m.count < 10) continue;
    out[i].gyro_mean = m.gyro_mean - sway_rps / scale;
  }
  return out;
}

// The direction of gravity in a hold and its 1σ (rad) from the samples' scatter.
std::pair<Vec3, double> hold_direction(std::span<const Sample> accel, const StaticInterval& h, const Affine& cal) {
  const std::vector<StaticInterval> one{h};
  const std::vector<FeaturePoint> fp = make_feature_points(accel, one);
  if (fp.empty()) return {Vec3::Zero(), 0};
  const Vec3 c = cal.apply(fp.front().mean);
  const Mat3 cov = cal.M * fp.front().cov * cal.M.transpose();
  return {c.normalized(), std::sqrt(std::max(0.0, cov.trace()) * 2.0 / 3.0) / c.norm()};
}

// A hand sways by about 0.1° during a hold, so the hold's mean gravity direction is not the
// one at its end (or start), where the integration begins (or ends). Each accelerometer sample
// is carried to the frame at t_ref by the gyro's own rotation (scale s, bias removed: for such
// small turns a rough scale is exact enough) before averaging.
Vec3 hold_direction_at(std::span<const Sample> accel, std::span<const Sample> gyro, const StaticInterval& h,
                       const Affine& cal, double scale, const Vec3& gyro_bias_raw, std::int64_t t_ref_us) {
  const auto range = gyro_range(gyro, h.t_begin_us, h.t_end_us);
  const std::size_t g0 = range.first, g1 = range.second;  // plain names: lambdas below use them
  if (g1 < g0 + 2) return Vec3::Zero();
  // q_k: rotation from the frame at gyro sample k to the frame at the hold's start.
  std::vector<Eigen::Quaterniond> q(g1 - g0, Eigen::Quaterniond::Identity());
  for (std::size_t k = g0 + 1; k < g1; ++k) {
    const Vec3 w = scale * (0.5 * (gyro[k - 1].value + gyro[k].value) - gyro_bias_raw);
    const double dt = static_cast<double>(gyro[k].t_us - gyro[k - 1].t_us) * 1e-6;
    const double ang = w.norm() * dt;
    const Eigen::Quaterniond dq = ang > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(ang, w.normalized()))
                                          : Eigen::Quaterniond::Identity();
    q[k - g0] = (q[k - 1 - g0] * dq).normalized();
  }
  auto nearest = [&](std::int64_t t) {
    const auto it = std::lower_bound(gyro.begin() + static_cast<std::ptrdiff_t>(g0), gyro.begin() + static_cast<std::ptrdiff_t>(g1),
                                     t, [](const Sample& s, std::int64_t x) { return s.t_us < x; });
    return std::min<std::size_t>(g1 - 1, static_cast<std::size_t>(it - gyro.begin())) - g0;
  };
  const Eigen::Quaterniond q_ref_inv = q[nearest(t_ref_us)].conjugate();
  // A hold's ends may hold the first or last instants of a move, whose linear acceleration tilts
  // the reading by degrees: the accelerometer is averaged over the inner part (0.2 s off each
  // end, at most a quarter), still carried to t_ref by the gyro over the whole hold.
  const std::size_t n = h.last >= h.first ? h.last - h.first + 1 : 0;
  const double dt_s = n > 1 ? static_cast<double>(h.t_end_us - h.t_begin_us) * 1e-6 / static_cast<double>(n - 1) : 0;
  const std::size_t trim = dt_s > 0 ? std::min(n / 4, static_cast<std::size_t>(std::lround(0.2 / dt_s))) : 0;
  Vec3 sum = Vec3::Zero();
  for (std::size_t i = h.first + trim; i + trim <= h.last && i < accel.size(); ++i)
    sum += q_ref_inv * (q[nearest(accel[i].t_us)] * cal.apply(accel[i].value));
  return sum.normalized();
}

struct TransitionCost {
  const Pair* p;
  Mat3 M0;
  Vec3 b;
  template <class T>
  bool operator()(const T* delta, T* r) const {
    Eigen::Matrix<T, 3, 3> D;
    D << delta[0], delta[1], delta[2], delta[3], delta[4], delta[5], delta[6], delta[7], delta[8];
    const Eigen::Matrix<T, 3, 3> M = (Eigen::Matrix<T, 3, 3>::Identity() + D) * M0.cast<T>();
    const detail::Vec4T<T> q = detail::integrate_rk4<T>(p->seg, M, b);
    const detail::Vec3T<T> pred = detail::rotate_back<T>(q, p->g_from.cast<T>());
    for (int i = 0; i < 3; ++i) r[i] = (pred(i) - T(p->g_to(i))) / T(p->sigma_rad);
    return true;
  }
};

Vec3 predicted(const Pair& p, const Mat3& M, const Vec3& b) {
  return detail::rotate_back<double>(detail::integrate_rk4<double>(p.seg, M, b), p.g_from);
}

double angle_deg(const Vec3& a, const Vec3& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * kDeg;
}

double total_cost(const std::vector<Pair>& pairs, const Mat3& M, const Vec3& b) {
  double c = 0;
  for (const Pair& p : pairs) c += ((predicted(p, M, b) - p.g_to) / p.sigma_rad).squaredNorm();
  return c;
}

// An isotropic scale to start from (raw counts have no known unit): a coarse log grid, then
// golden section on log10(s).
double initial_scale(const std::vector<Pair>& pairs, const Vec3& b) {
  auto cost = [&](double lg) { return total_cost(pairs, Mat3::Identity() * std::pow(10.0, lg), b); };
  double best = 0, best_c = INFINITY;
  for (double lg = -8; lg <= 3; lg += 0.25)
    if (const double c = cost(lg); c < best_c) best_c = c, best = lg;
  double lo = best - 0.25, hi = best + 0.25;
  const double gr = (std::sqrt(5.0) - 1) / 2;
  for (int i = 0; i < 60; ++i) {
    const double x1 = hi - gr * (hi - lo), x2 = lo + gr * (hi - lo);
    (cost(x1) < cost(x2) ? hi : lo) = (cost(x1) < cost(x2) ? x2 : x1);
  }
  return std::pow(10.0, (lo + hi) / 2);
}

struct DeltaFit {
  std::array<double, 9> delta{};
  Eigen::Matrix<double, 9, 9> cov = Eigen::Matrix<double, 9, 9>::Zero();
  Eigen::Matrix<double, 9, 9> info = Eigen::Matrix<double, 9, 9>::Zero();
  ceres::Solver::Summary summary;
  double chi2_per_dof = 1;
};

// B of the sandwich estimator: Σ gᵢgᵢᵀ plus the cross terms of transitions that share a hold,
// gᵢ = Jᵢᵀrᵢ the score of transition i (3 residuals per transition, in order).
Eigen::MatrixXd residual_meat(const std::vector<Pair>& pairs, const Eigen::MatrixXd& J, const std::vector<double>& res,
                              const std::vector<int>& free, const Eigen::MatrixXd& A_inv) {
  const std::size_t P = pairs.size(), nf = free.size();
  std::vector<Eigen::VectorXd> g(P, Eigen::VectorXd::Zero(static_cast<Eigen::Index>(nf)));
  for (std::size_t i = 0; i < P; ++i) {
    if (static_cast<Eigen::Index>(3 * i + 2) >= J.rows()) continue;
    Eigen::MatrixXd Ji(3, static_cast<Eigen::Index>(nf));
    Eigen::Vector3d ri;
    for (int c = 0; c < 3; ++c) {
      const auto row = static_cast<Eigen::Index>(3 * i + static_cast<std::size_t>(c));
      for (std::size_t k = 0; k < nf; ++k) Ji(c, static_cast<Eigen::Index>(k)) = J(row, free[k]);
      ri(c) = res[static_cast<std::size_t>(row)];
    }
    // A transition's own pull on the fit shrinks its residual: (I − Hᵢᵢ)⁻¹ undoes that (HC3).
    const Eigen::Matrix3d H = Ji * A_inv * Ji.transpose();
    const Eigen::Vector3d r_full = (Eigen::Matrix3d::Identity() - H).completeOrthogonalDecomposition().solve(ri);
    g[i] = Ji.transpose() * r_full;
  }
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(nf), static_cast<Eigen::Index>(nf));
  for (std::size_t i = 0; i < P; ++i) {
    B += g[i] * g[i].transpose();
    if (i + 1 < P && pairs[i].to.t_begin_us == pairs[i + 1].from.t_begin_us)
      B += g[i] * g[i + 1].transpose() + g[i + 1] * g[i].transpose();
  }
  // The cross terms can leave B indefinite for few transitions: its negative part is dropped.
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(B);
  return es.eigenvectors() * es.eigenvalues().cwiseMax(0.0).asDiagonal() * es.eigenvectors().transpose();
}

// The bias removed over every transition comes from one line through the same holds, so its
// error is one error shared by all of them, not an independent one per transition: when the
// board turns the same way each time (about one axis), that shared error looks exactly like a
// scale error and no residual shows it. Its effect on the solution, Δ += G·δb with
// G = −A⁻¹JΔᵀJb, goes into the covariance as G·Σb·Gᵀ ("consider" covariance).
void add_common_bias(const std::vector<Pair>& pairs, const Mat3& M0, const Vec3& sigma_b, const Eigen::MatrixXd& J_full,
                     const std::vector<int>& free, const Eigen::MatrixXd& A_inv, DeltaFit* f) {
  if (!(sigma_b.array() > 0).any()) return;
  Mat3 D;
  D << f->delta[0], f->delta[1], f->delta[2], f->delta[3], f->delta[4], f->delta[5], f->delta[6], f->delta[7], f->delta[8];
  const Mat3 M = (Mat3::Identity() + D) * M0;
  const auto rows = static_cast<Eigen::Index>(3 * pairs.size());
  if (J_full.rows() < rows) return;
  Eigen::MatrixXd Jb(rows, 3);
  for (int k = 0; k < 3; ++k) {
    const double h = sigma_b(k) > 0 ? sigma_b(k) : 1e-9;
    const Vec3 e = Vec3::Unit(k) * h;
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      const Vec3 d = (predicted(pairs[i], M, e) - predicted(pairs[i], M, -e)) / (2 * h * pairs[i].sigma_rad);
      Jb.block<3, 1>(static_cast<Eigen::Index>(3 * i), k) = d;
    }
  }
  Eigen::MatrixXd Jf(rows, static_cast<Eigen::Index>(free.size()));
  for (std::size_t c = 0; c < free.size(); ++c) Jf.col(static_cast<Eigen::Index>(c)) = J_full.col(free[c]).head(rows);
  const Eigen::MatrixXd G = -A_inv * Jf.transpose() * Jb;
  const Eigen::MatrixXd add = G * sigma_b.cwiseAbs2().asDiagonal() * G.transpose();
  for (std::size_t i = 0; i < free.size(); ++i)
    for (std::size_t j = 0; j < free.size(); ++j) f->cov(free[i], free[j]) += add(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j));
}

// Fits Δ (M = (I + Δ) M0) with the entries in `held` fixed at 0.
DeltaFit fit_delta(const std::vector<Pair>& pairs, const Mat3& M0, const Vec3& common_bias_sigma, const std::vector<int>& held,
                   int max_iterations) {
  DeltaFit f;
  ceres::Problem problem;
  for (const Pair& p : pairs) {
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<TransitionCost, 3, 9>(new TransitionCost{&p, M0, Vec3::Zero()}),
                             new ceres::HuberLoss(3.0), f.delta.data());
  }
  if (!held.empty()) problem.SetManifold(f.delta.data(), new ceres::SubsetManifold(9, held));
  ceres::Solver::Options so;
  so.max_num_iterations = max_iterations;
  so.linear_solver_type = ceres::DENSE_QR;
  ceres::Solve(so, &problem, &f.summary);
  // Information from the Jacobian at the solution (numerically: the cost is small-residual).
  ceres::Problem::EvaluateOptions eo;
  ceres::CRSMatrix J;
  std::vector<double> res;
  problem.Evaluate(eo, nullptr, &res, nullptr, &J);
  Eigen::MatrixXd Jd = Eigen::MatrixXd::Zero(J.num_rows, J.num_cols);
  for (int r = 0; r < J.num_rows; ++r)
    for (int k = J.rows[r]; k < J.rows[r + 1]; ++k) Jd(r, J.cols[k]) = J.values[k];
  std::vector<int> free;
  for (int k = 0; k < 9; ++k)
    if (std::find(held.begin(), held.end(), k) == held.end()) free.push_back(k);
  // With entries held, the Jacobian has the free ones' columns only (the manifold's tangent).
  Eigen::MatrixXd full = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(res.size()), 9);
  for (Eigen::Index c = 0; c < Jd.cols() && c < static_cast<Eigen::Index>(free.size()); ++c) full.col(free[c]) = Jd.col(c);
  f.info = full.transpose() * full;
  const double dof = std::max(1.0, 2.0 * static_cast<double>(pairs.size()) - static_cast<double>(free.size()));
  f.chi2_per_dof = std::max(1.0, 2.0 * f.summary.final_cost / dof);
  Eigen::MatrixXd sub(free.size(), free.size());
  for (std::size_t i = 0; i < free.size(); ++i)
    for (std::size_t j = 0; j < free.size(); ++j) sub(i, j) = f.info(free[i], free[j]);
  const Eigen::MatrixXd sub_inv = sub.completeOrthogonalDecomposition().pseudoInverse();
  const Eigen::MatrixXd meat = residual_meat(pairs, full, res, free, sub_inv);
  // Consecutive transitions share a hold (its direction ends one and starts the next), and the
  // residuals hold more than white noise (a hand's sway, the bias's drift): the sandwich
  // A⁻¹BA⁻¹ with B from the residuals themselves, neighbours included, keeps σ honest; never
  // below the white-noise σ.
  const double n = 2.0 * static_cast<double>(pairs.size()), pf = static_cast<double>(free.size());
  const Eigen::MatrixXd sandwich = sub_inv * meat * sub_inv;
  (void)n, (void)pf;
  const Eigen::MatrixXd white = sub_inv * f.chi2_per_dof;
  for (std::size_t i = 0; i < free.size(); ++i)
    for (std::size_t j = 0; j < free.size(); ++j) f.cov(free[i], free[j]) = sandwich(i, j);
  for (std::size_t i = 0; i < free.size(); ++i)
    if (f.cov(free[i], free[i]) < white(i, i)) {
      // Scale that parameter's row and column up to the white-noise variance.
      const double k = std::sqrt(white(i, i) / std::max(f.cov(free[i], free[i]), 1e-300));
      for (int j = 0; j < 9; ++j) f.cov(free[i], j) *= k, f.cov(j, free[i]) *= k;
    }
  add_common_bias(pairs, M0, common_bias_sigma, full, free, sub_inv, &f);
  return f;
}

// Names of the Δ entries in gyro_misalign's terms (rows: accelerometer axis, columns: gyro axis).
const char* kDeltaNames[9] = {"sx", "txy", "txz", "tyx", "sy", "tyz", "tzx", "tzy", "sz"};

// Sample times on the sensor's own grid: timestamps jittered about a regular period (and
// samples lost) are put back on the least-squares line t = a + b k; integration errors from
// jitter would otherwise grow with the rate. Irregular times are kept as they are.
void regularize_times(std::vector<double>* t_s) {
  std::vector<double>& t = *t_s;
  if (t.size() < 4) return;
  std::vector<double> dt;
  for (std::size_t i = 1; i < t.size(); ++i) dt.push_back(t[i] - t[i - 1]);
  const double period = detail::median_inplace(dt);
  if (!(period > 0)) return;
  std::vector<double> k(t.size());
  double sk = 0, st = 0, skk = 0, skt = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    k[i] = std::round((t[i] - t[0]) / period);
    if (std::abs(t[i] - t[0] - k[i] * period) > 0.3 * period) return;  // not a regular grid
    sk += k[i], st += t[i], skk += k[i] * k[i], skt += k[i] * t[i];
  }
  const double n = static_cast<double>(t.size()), den = n * skk - sk * sk;
  if (!(den > 0)) return;
  const double slope = (n * skt - sk * st) / den, icpt = (st - slope * sk) / n;
  for (std::size_t i = 0; i < t.size(); ++i) t[i] = icpt + slope * k[i];
  if (t[0] != 0) {
    const double t0 = t[0];
    for (double& x : t) x -= t0;
  }
}

// The bias near time t: a line through the mean rates of the holds within a minute of t (at
// least the three nearest). A hold's mean rate is not only the bias: a hand turns the board by
// a tenth of a degree during a hold (sway), a mean rate of up to 0.1 deg/s, different for every
// hold; a line through several holds averages that out where the line between two neighbours
// would carry it into the transition whole. Its σ from the holds' scatter about the line.
struct LocalBias {
  Vec3 a = Vec3::Zero(), slope = Vec3::Zero();  // bias(t) = a + slope·(t − t_mid_s)
  double t_mid_s = 0;
  Vec3 sigma_mid = Vec3::Zero();                 // 1σ per axis at t_mid
  Vec3 at(double t_s) const { return a + slope * (t_s - t_mid_s); }
};

LocalBias local_bias(const std::vector<HoldStats>& hs, std::span<const StaticInterval> holds, double t_s, double white_var) {
  std::vector<std::pair<double, std::size_t>> by_distance;
  for (std::size_t i = 0; i < holds.size(); ++i)
    if (hs[i].count > 0) {
      const double th = 0.5 * static_cast<double>(holds[i].t_begin_us + holds[i].t_end_us) * 1e-6;
      by_distance.emplace_back(std::abs(th - t_s), i);
    }
  std::sort(by_distance.begin(), by_distance.end());
  std::vector<std::size_t> use;
  for (const auto& [d, i] : by_distance)
    if (d <= 60 || use.size() < 3) use.push_back(i);
  LocalBias lb;
  lb.t_mid_s = t_s;
  const double n = static_cast<double>(use.size());
  if (use.empty()) return lb;
  double tbar = 0;
  Vec3 ybar = Vec3::Zero();
  for (std::size_t i : use) tbar += 0.5 * static_cast<double>(holds[i].t_begin_us + holds[i].t_end_us) * 1e-6 / n, ybar += hs[i].gyro_mean / n;
  double stt = 0;
  Vec3 sty = Vec3::Zero();
  for (std::size_t i : use) {
    const double dt = 0.5 * static_cast<double>(holds[i].t_begin_us + holds[i].t_end_us) * 1e-6 - tbar;
    stt += dt * dt, sty += dt * (hs[i].gyro_mean - ybar);
  }
  lb.slope = use.size() >= 3 && stt > 0 ? Vec3(sty / stt) : Vec3::Zero();
  lb.a = ybar + lb.slope * (t_s - tbar);
  Vec3 rss = Vec3::Zero();
  for (std::size_t i : use) {
    const double th = 0.5 * static_cast<double>(holds[i].t_begin_us + holds[i].t_end_us) * 1e-6;
    rss += (hs[i].gyro_mean - (ybar + lb.slope * (th - tbar))).cwiseAbs2();
  }
  const double dof = std::max(1.0, n - (use.size() >= 3 ? 2.0 : 1.0));
  const Vec3 v = (rss / dof).cwiseMax(white_var);
  const double lever = 1 / n + (stt > 0 ? (t_s - tbar) * (t_s - tbar) / stt : 0);
  lb.sigma_mid = (v * lever).cwiseSqrt();
  return lb;
}

// Consecutive holds, each pair with the gyro readings between them.
std::vector<Pair> make_pairs(std::span<const Sample> accel, std::span<const Sample> gyro,
                             std::span<const StaticInterval> holds, const Affine& accel_cal, const GyroTaskOptions& o,
                             double white_sigma, bool local_line, double scale) {
  std::vector<Pair> out;
  const std::vector<HoldStats> all = hold_gyro_sway_removed(gyro, holds, accel, accel_cal, scale);
  double mean_count = 0;
  for (const HoldStats& h : all) mean_count += static_cast<double>(h.count) / static_cast<double>(std::max<std::size_t>(1, all.size()));
  const double white_var = white_sigma * white_sigma / std::max(1.0, mean_count);
  for (std::size_t i = 0; i + 1 < holds.size(); ++i) {
    const StaticInterval &h0 = holds[i], &h1 = holds[i + 1];
    if (static_cast<double>(h1.t_begin_us - h0.t_end_us) * 1e-6 > o.max_transition_s) continue;
    const auto [d0, s0] = hold_direction(accel, h0, accel_cal);
    const auto [d1, s1] = hold_direction(accel, h1, accel_cal);
    if (!(d0.allFinite() && d1.allFinite()) || d0.isZero() || d1.isZero()) continue;
    if (angle_deg(d0, d1) < o.min_rotation_deg) continue;
    Pair p;
    p.g_from = d0, p.g_to = d1;
    p.sigma_rad = std::max(1e-6, std::hypot(s0, s1));
    p.t_from_us = h0.t_end_us, p.t_to_us = h1.t_begin_us;
    const auto [a, b] = gyro_range(gyro, h0.t_end_us, h1.t_begin_us);
    if (b < a + 2) continue;
    if (all[i].count == 0 || all[i + 1].count == 0) continue;
    const double t_mid_s = 0.5 * static_cast<double>(h0.t_end_us + h1.t_begin_us) * 1e-6;
    // Or the line between the two neighbours' mean rates: what a bias that drifts faster than
    // the hand sways wants (imu_tk's Xsens recording). calibrate_gyro keeps the better fit.
    LocalBias lb = local_bias(all, holds, t_mid_s, white_var);
    if (!local_line) {
      const double t0 = static_cast<double>(h0.t_end_us) * 1e-6, t1 = static_cast<double>(h1.t_begin_us) * 1e-6;
      lb.t_mid_s = t0;
      lb.a = all[i].gyro_mean;
      lb.slope = (all[i + 1].gyro_mean - all[i].gyro_mean) / std::max(1e-6, t1 - t0);
      const double n0 = static_cast<double>(all[i].count), n1 = static_cast<double>(all[i + 1].count);
      lb.sigma_mid = Vec3::Constant(white_sigma * std::sqrt((1 / n0 + 1 / n1) / 4));
    }
    p.bias_sigma_rps = std::sqrt(lb.sigma_mid.squaredNorm() / 3);
    p.bias_sigma_axes = lb.sigma_mid;
    const double t_lo = static_cast<double>(h0.t_end_us) * 1e-6, t_hi = static_cast<double>(h1.t_begin_us) * 1e-6;
    for (std::size_t k = a; k < b; ++k) {
      p.seg.raw.push_back(gyro[k].value - lb.at(std::clamp(static_cast<double>(gyro[k].t_us) * 1e-6, t_lo, t_hi)));
      p.seg.t_s.push_back(static_cast<double>(gyro[k].t_us - gyro[a].t_us) * 1e-6);
    }
    regularize_times(&p.seg.t_s);
    p.from = h0, p.to = h1;
    out.push_back(std::move(p));
  }
  return out;
}

// The pairs' gravity directions at the transition's ends, sway removed (needs a scale).
void compensate_sway(std::vector<Pair>* pairs, std::span<const Sample> accel, std::span<const Sample> gyro,
                     const Affine& accel_cal, double scale) {
  for (Pair& p : *pairs) {
    const std::vector<StaticInterval> both{p.from, p.to};
    const std::vector<HoldStats> hs = hold_gyro_sway_removed(gyro, both, accel, accel_cal, scale);
    const Vec3 d0 = hold_direction_at(accel, gyro, p.from, accel_cal, scale, hs[0].gyro_mean, p.from.t_end_us);
    const Vec3 d1 = hold_direction_at(accel, gyro, p.to, accel_cal, scale, hs[1].gyro_mean, p.to.t_begin_us);
    if (d0.allFinite() && d1.allFinite() && !d0.isZero() && !d1.isZero()) p.g_from = d0, p.g_to = d1;
  }
}

// The gyro's white noise per sample and axis (raw units), from second differences inside the
// holds: they cancel the hand's tremor and sway (slow next to the sample rate), not the noise.
double gyro_white_sigma(std::span<const Sample> gyro, std::span<const StaticInterval> holds) {
  double sum = 0;
  std::size_t n = 0;
  for (const StaticInterval& h : holds) {
    const auto [a, b] = gyro_range(gyro, h.t_begin_us, h.t_end_us);
    for (std::size_t k = a + 1; k + 1 < b; ++k) {
      sum += (gyro[k].value - 0.5 * (gyro[k - 1].value + gyro[k + 1].value)).squaredNorm() / 1.5;
      n += 3;
    }
  }
  return n ? std::sqrt(sum / static_cast<double>(n)) : 0.0;
}

// The bias: minus the holds' mean rate (weighted by their samples); its σ from the spread of
// the holds' means (the bias drifts), never below the white-noise figure.
struct Bias {
  Vec3 b = Vec3::Zero(), sigma = Vec3::Zero();
  double spread = 0;
};

Bias bias_from_holds(std::span<const Sample> gyro, std::span<const StaticInterval> holds) {
  const std::vector<HoldStats> hs = hold_gyro(gyro, holds);
  Bias out;
  double n = 0;
  Vec3 sum = Vec3::Zero();
  for (const HoldStats& h : hs)
    if (h.count > 0) sum += h.gyro_mean * static_cast<double>(h.count), n += static_cast<double>(h.count);
  if (n == 0) return out;
  const Vec3 mean = sum / n;
  Vec3 var = Vec3::Zero();
  std::size_t k = 0;
  for (const HoldStats& h : hs)
    if (h.count > 0) var += (h.gyro_mean - mean).cwiseAbs2(), ++k;
  var /= static_cast<double>(std::max<std::size_t>(1, k - 1));
  out.b = -mean;
  out.sigma = (var / static_cast<double>(std::max<std::size_t>(1, k))).cwiseSqrt();
  out.spread = std::sqrt(var.sum());
  return out;
}

// Entries of Δ the rotations do not determine (relative 1σ above 1 %): held at the guess.
std::vector<int> undetermined(const Eigen::Matrix<double, 9, 9>& info, double chi2) {
  std::vector<int> held;
  const Eigen::MatrixXd inv = Eigen::MatrixXd(info).completeOrthogonalDecomposition().pseudoInverse() * chi2;
  for (int k = 0; k < 9; ++k)
    if (!(info(k, k) > 0) || !(std::sqrt(std::max(0.0, inv(k, k))) < 0.01)) held.push_back(k);
  return held;
}

// A term the rotations do not determine is held at the isotropic guess, but its true value is
// not the guess: a MEMS gyro's scale is within about 2 % and its axes within about 1 degree of
// the package's (datasheet sensitivity tolerance and cross-axis sensitivity, plus mounting). That
// prior spreads into the terms it is correlated with: with K = A_ff⁻¹·A_fh from the information
// of the fit with every term free, cov_ff += K·Σp·Kᵀ, cov_fh = −K·Σp, cov_hh = Σp.
void add_held_prior(const Eigen::Matrix<double, 9, 9>& info, const std::vector<int>& held, Eigen::Matrix<double, 9, 9>* cov) {
  std::vector<int> free;
  for (int k = 0; k < 9; ++k)
    if (std::find(held.begin(), held.end(), k) == held.end()) free.push_back(k);
  const auto nf = static_cast<Eigen::Index>(free.size()), nh = static_cast<Eigen::Index>(held.size());
  Eigen::MatrixXd Aff(nf, nf), Afh(nf, nh);
  Eigen::VectorXd prior(nh);
  for (Eigen::Index i = 0; i < nf; ++i) {
    for (Eigen::Index j = 0; j < nf; ++j) Aff(i, j) = info(free[static_cast<std::size_t>(i)], free[static_cast<std::size_t>(j)]);
    for (Eigen::Index j = 0; j < nh; ++j) Afh(i, j) = info(free[static_cast<std::size_t>(i)], held[static_cast<std::size_t>(j)]);
  }
  for (Eigen::Index j = 0; j < nh; ++j) {
    const int k = held[static_cast<std::size_t>(j)];
    prior(j) = (k == 0 || k == 4 || k == 8) ? 0.02 : 0.02;  // scale 2 %, misalignment 0.02 rad
  }
  const Eigen::MatrixXd K = Aff.completeOrthogonalDecomposition().solve(Afh);
  const Eigen::MatrixXd Sp = prior.cwiseAbs2().asDiagonal();
  const Eigen::MatrixXd ff = K * Sp * K.transpose(), fh = -K * Sp;
  for (Eigen::Index i = 0; i < nf; ++i) {
    for (Eigen::Index j = 0; j < nf; ++j) (*cov)(free[static_cast<std::size_t>(i)], free[static_cast<std::size_t>(j)]) += ff(i, j);
    for (Eigen::Index j = 0; j < nh; ++j) {
      (*cov)(free[static_cast<std::size_t>(i)], held[static_cast<std::size_t>(j)]) = fh(i, j);
      (*cov)(held[static_cast<std::size_t>(j)], free[static_cast<std::size_t>(i)]) = fh(i, j);
    }
  }
  for (Eigen::Index j = 0; j < nh; ++j) (*cov)(held[static_cast<std::size_t>(j)], held[static_cast<std::size_t>(j)]) = Sp(j, j);
}

// The native parameters at Δ and b, and their covariance through numerical Jacobians
// (from_affine is exact, and smooth near the solution).
void native_params(const SensorModel& m, const Mat3& M0, const DeltaFit& f, const Bias& bias, Calibration* cal) {
  auto params_at = [&](const std::array<double, 9>& d, const Vec3& b) {
    Mat3 D;
    D << d[0], d[1], d[2], d[3], d[4], d[5], d[6], d[7], d[8];
    return m.from_affine(Affine{(Mat3::Identity() + D) * M0, b});
  };
  const std::vector<double> p = params_at(f.delta, bias.b);
  const int n = static_cast<int>(p.size());
  Eigen::MatrixXd Jd(n, 9), Jb(n, 3);
  for (int k = 0; k < 9; ++k) {
    std::array<double, 9> hi = f.delta, lo = f.delta;
    hi[k] += 1e-7, lo[k] -= 1e-7;
    const auto a = params_at(hi, bias.b), c = params_at(lo, bias.b);
    for (int i = 0; i < n; ++i) Jd(i, k) = (a[i] - c[i]) / 2e-7;
  }
  for (int k = 0; k < 3; ++k) {
    const double h = 1e-6 * std::max(1.0, std::abs(bias.b(k)));
    Vec3 hi = bias.b, lo = bias.b;
    hi(k) += h, lo(k) -= h;
    const auto a = params_at(f.delta, hi), c = params_at(f.delta, lo);
    for (int i = 0; i < n; ++i) Jb(i, k) = (a[i] - c[i]) / (2 * h);
  }
  const Eigen::Matrix3d cov_b = bias.sigma.cwiseAbs2().asDiagonal();
  cal->params = p;
  cal->covariance = Jd * f.cov * Jd.transpose() + Jb * cov_b * Jb.transpose();
  cal->sigma.resize(p.size());
  for (int i = 0; i < n; ++i) cal->sigma[i] = std::sqrt(std::max(0.0, cal->covariance(i, i)));
  Mat3 D;
  D << f.delta[0], f.delta[1], f.delta[2], f.delta[3], f.delta[4], f.delta[5], f.delta[6], f.delta[7], f.delta[8];
  cal->affine = Affine{(Mat3::Identity() + D) * M0, bias.b};
}

Residuals errors_of(const std::vector<GyroTransition>& ts, bool after) {
  Residuals r;
  double sq = 0;
  for (const GyroTransition& t : ts) {
    const double e = after ? t.error_after_deg : t.error_before_deg;
    sq += e * e, r.max = std::max(r.max, e), ++r.n;
  }
  r.rms = r.n ? std::sqrt(sq / static_cast<double>(r.n)) : 0;
  return r;
}

GyroReport report_of(const std::vector<Pair>& pairs, const Mat3& M0, const Affine& fitted, const std::vector<int>& held,
                     const Bias& bias) {
  GyroReport rep;
  rep.bias_spread = bias.spread;
  for (const Pair& p : pairs) {
    GyroTransition t;
    t.t_from_us = p.t_from_us, t.t_to_us = p.t_to_us, t.measured = p.g_to;
    t.predicted_before = predicted(p, M0, Vec3::Zero());
    t.predicted_after = predicted(p, fitted.M, Vec3::Zero());
    t.error_before_deg = angle_deg(t.predicted_before, p.g_to);
    t.error_after_deg = angle_deg(t.predicted_after, p.g_to);
    Vec3 turned = Vec3::Zero();
    for (std::size_t k = 0; k + 1 < p.seg.raw.size(); ++k) {
      const Vec3 w = fitted.M * p.seg.raw[k] * (p.seg.t_s[k + 1] - p.seg.t_s[k]);
      turned += w;
      rep.observability.rotation_deg_per_axis += w.cwiseAbs() * kDeg;
    }
    t.rotation_deg = turned.norm() * kDeg;
    t.axis = turned.norm() > 0 ? Vec3(turned.normalized()) : Vec3::UnitX();
    rep.transitions.push_back(t);
  }
  for (int k = 0; k < 9; ++k)
    (std::find(held.begin(), held.end(), k) == held.end() ? rep.observability.determined : rep.observability.undetermined)
        .push_back(kDeltaNames[k]);
  return rep;
}

Termination termination_of(const ceres::Solver::Summary& s) {
  switch (s.termination_type) {
    case ceres::CONVERGENCE: return Termination::kConverged;
    case ceres::NO_CONVERGENCE: return Termination::kMaxIterations;
    default: return Termination::kFailed;
  }
}

Expected<SensorResult> assemble_gyro_result(const SensorModel& m, const std::vector<Pair>& pairs, const Mat3& M0,
                                            const Bias& bias, const DeltaFit& f, const std::vector<int>& held,
                                            GyroReport* report) {
  SensorResult r;
  Calibration& cal = r.calibration;
  cal.sensor = SensorId{SensorKind::kGyro, 0};
  cal.model = m.name();
  cal.solver = "ceres_lm (rotations between holds, RK4)";
  cal.param_names = m.param_names();
  native_params(m, M0, f, bias, &cal);
  // A scale far from 1 means the readings are not rad/s (raw counts).
  cal.raw_unit = to_string(std::abs(std::log10(M0(0, 0))) > 1 ? Unit::kCounts : Unit::kRadps);
  cal.calibrated_unit = "rad/s";
  r.summary.params = cal.params;
  r.summary.covariance = cal.covariance;
  r.summary.sigma = cal.sigma;
  r.summary.termination = termination_of(f.summary);
  r.summary.message = f.summary.message;
  r.summary.iterations = static_cast<int>(f.summary.iterations.size());
  r.summary.final_cost = f.summary.final_cost;
  r.summary.residual_sigma = std::sqrt(f.chi2_per_dof);
  for (const auto& it : f.summary.iterations) r.summary.cost_history.push_back(it.cost);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 9, 9>> es(f.info);
  r.summary.condition = es.eigenvalues().minCoeff() > 0 ? es.eigenvalues().maxCoeff() / es.eigenvalues().minCoeff() : INFINITY;
  if (!r.summary.is_usable()) return make_error(ErrorCode::kNoConvergence, "gyro fit: " + f.summary.message);
  GyroReport rep = report_of(pairs, M0, cal.affine, held, bias);
  rep.observability.condition = r.summary.condition;
  r.before = errors_of(rep.transitions, false);
  r.after = errors_of(rep.transitions, true);
  r.target = Target{0, "deg", "gravity direction between holds", 0};
  r.samples_used = 0;
  for (const Pair& p : pairs) r.samples_used += p.seg.raw.size();
  if (!rep.observability.undetermined.empty()) {
    std::string names;
    for (const auto& n : rep.observability.undetermined) names += (names.empty() ? "" : ", ") + n;
    r.warnings.push_back("the rotations do not determine " + names +
                         ": held at the isotropic guess (turn about every axis between holds to determine them)");
  }
  r.gyro = rep;
  if (report) *report = std::move(rep);
  return r;
}

// One fit with one way of removing the bias (see make_pairs).
struct Attempt {
  std::vector<Pair> pairs;
  Mat3 M0 = Mat3::Identity();
  DeltaFit f;
  std::vector<int> held;
  double after_rms_rad = 0;
  std::string error;
};

Attempt attempt_fit(std::span<const Sample> accel, std::span<const Sample> gyro, std::span<const StaticInterval> holds,
                    const Affine& accel_cal, const GyroTaskOptions& options, double sg, bool local_line) {
  Attempt a;
  a.pairs = make_pairs(accel, gyro, holds, accel_cal, options, sg, local_line, 0.0);
  std::vector<Pair>& pairs = a.pairs;
  if (pairs.size() < 4) {
    a.error = fmt::format("the gyro needs rotations between at least 4 pairs of holds, got {} (of {} holds); "
                          "turn the board from one still pose to the next",
                          pairs.size(), holds.size());
    return a;
  }
  double s0 = initial_scale(pairs, Vec3::Zero());
  // Again with each hold's sway taken out of its mean rate (which needs a scale).
  {
    std::vector<Pair> again = make_pairs(accel, gyro, holds, accel_cal, options, sg, local_line, s0);
    if (again.size() == pairs.size()) pairs = std::move(again), s0 = initial_scale(pairs, Vec3::Zero());
  }
  // Each transition's σ also holds the gyro's angle random walk over its duration, and the
  // bias removed, known to bias_sigma per axis (over the transition it turns the direction by
  // T·e, two tangent axes of it).
  Vec3 common_bias_sigma = Vec3::Zero();
  if (local_line) {
    for (const Pair& p : pairs) common_bias_sigma += p.bias_sigma_axes.cwiseAbs2() / static_cast<double>(pairs.size());
    common_bias_sigma = common_bias_sigma.cwiseSqrt();
  }
  for (Pair& p : pairs) {
    const double T = p.seg.t_s.back(), dt = T / static_cast<double>(p.seg.t_s.size() - 1);
    const double bias_var = 2 * T * T * (s0 * p.bias_sigma_rps) * (s0 * p.bias_sigma_rps);
    p.sigma_rad = std::sqrt(p.sigma_rad * p.sigma_rad + (s0 * sg) * (s0 * sg) * dt * T + bias_var);
  }
  s0 = initial_scale(pairs, Vec3::Zero());
  compensate_sway(&pairs, accel, gyro, accel_cal, s0);
  s0 = initial_scale(pairs, Vec3::Zero());
  a.M0 = Mat3::Identity() * s0;
  a.f = fit_delta(pairs, a.M0, common_bias_sigma, {}, options.max_iterations);
  a.held = undetermined(a.f.info, a.f.chi2_per_dof);
  if (a.held.size() == 9) {
    a.error = "the rotations between the holds determine none of the gyro's scales and misalignments (each 1 sigma above 1 %); "
              "turn the board further, about every axis, between still poses";
    return a;
  }
  if (!a.held.empty()) {
    const Eigen::Matrix<double, 9, 9> info_all = a.f.info;
    a.f = fit_delta(pairs, a.M0, common_bias_sigma, a.held, options.max_iterations);
    add_held_prior(info_all, a.held, &a.f.cov);
  }
  Mat3 D;
  D << a.f.delta[0], a.f.delta[1], a.f.delta[2], a.f.delta[3], a.f.delta[4], a.f.delta[5], a.f.delta[6], a.f.delta[7], a.f.delta[8];
  double sq = 0;
  for (const Pair& p : pairs) sq += std::pow(angle_deg(predicted(p, (Mat3::Identity() + D) * a.M0, Vec3::Zero()), p.g_to) / kDeg, 2);
  a.after_rms_rad = std::sqrt(sq / static_cast<double>(pairs.size()));
  return a;
}

}  // namespace

Expected<SensorResult> calibrate_gyro(const Registry& registry, std::span<const Sample> accel,
                                      std::span<const Sample> gyro, std::span<const StaticInterval> holds,
                                      const Affine& accel_cal, const GyroTaskOptions& options, GyroReport* report) {
  std::string why;
  if (!options.is_valid(&why)) return make_error(ErrorCode::kInvalidArgument, why);
  auto model = registry.model(options.model);
  if (!model) return model.error();
  if (options.model != "gyro_misalign")
    return make_error(ErrorCode::kInvalidArgument, "the gyro calibration needs the gyro_misalign model, not " + options.model);
  if (gyro.size() < 10) return make_error(ErrorCode::kInsufficientData, "no gyroscope samples");
  const Bias bias = bias_from_holds(gyro, holds);
  const double sg = gyro_white_sigma(gyro, holds);
  Attempt best;
  for (bool local_line : {true, false}) {
    Attempt a = attempt_fit(accel, gyro, holds, accel_cal, options, sg, local_line);
    if (!a.error.empty()) return make_error(ErrorCode::kInsufficientData, a.error);
    if (best.pairs.empty() || a.after_rms_rad < best.after_rms_rad) best = std::move(a);
  }
  const std::vector<Pair>& pairs = best.pairs;
  const Mat3& M0 = best.M0;
  const DeltaFit& f = best.f;
  const std::vector<int>& held = best.held;
  return assemble_gyro_result(**model, pairs, M0, bias, f, held, report);
}

}  // namespace imucal
