// The thermal offset polynomial fitted to block means of still data (weighted least squares),
// and the firmwares' evaluation formulas.
#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include <Eigen/Dense>

#include "imucal/thermal.hpp"

namespace imucal {

std::string_view to_string(ThermalSensor s) {
  switch (s) {
    case ThermalSensor::kAccel: return "accel";
    case ThermalSensor::kGyro: return "gyro";
    case ThermalSensor::kBaro: return "baro";
  }
  return "?";
}

double ThermalPolynomial::offset(int axis, double temp_degc) const {
  const double dt = std::clamp(temp_degc, tmin_degc, tmax_degc) - tref_degc;
  double v = 0, p = 1;
  for (int k = 0; k < coeff.cols(); ++k, p *= dt) v += coeff(axis, k) * p;
  return v;
}

Vec3 ThermalPolynomial::offset3(double temp_degc) const {
  return Vec3(offset(0, temp_degc), offset(1, temp_degc), offset(2, temp_degc));
}

bool ThermalTaskOptions::is_valid(std::string* why) const {
  auto no = [&](std::string w) {
    if (why) *why = std::move(w);
    return false;
  };
  if (imu_order < 1 || imu_order > 3) return no("the accelerometer/gyro thermal order must be 1..3 (the firmwares store 3)");
  if (baro_order < 1 || baro_order > 5) return no("the barometer thermal order must be 1..5 (PX4 stores 5)");
  if (!(block_s >= 0.1 && block_s <= 600)) return no("the thermal block length must be in [0.1, 600] s");
  if (!(min_span_degc >= 0.5 && min_span_degc <= 200)) return no("the minimum temperature span must be in [0.5, 200] degC");
  return true;
}

std::optional<double> temperature_at(const std::vector<TemperatureReading>& r, std::int64_t t_us) {
  if (r.empty()) return std::nullopt;
  auto it = std::lower_bound(r.begin(), r.end(), t_us, [](const TemperatureReading& a, std::int64_t t) { return a.t_us < t; });
  if (it == r.begin()) return r.front().temp_degc;
  if (it == r.end()) return r.back().temp_degc;
  const auto& b = *it;
  const auto& a = *(it - 1);
  if (b.t_us == a.t_us) return b.temp_degc;
  const double f = (static_cast<double>(t_us) - static_cast<double>(a.t_us)) / (static_cast<double>(b.t_us) - static_cast<double>(a.t_us));
  return a.temp_degc + f * (b.temp_degc - a.temp_degc);
}

Vec3 ArduPilotTcal::correction(const Eigen::Matrix3d& c, double temp_degc, double cal_temp_degc) const {
  const double tmid = 0.5 * (tmin_degc + tmax_degc);
  auto p = [&](double td) { return Vec3((c.col(0) + (c.col(1) + c.col(2) * td) * td) * td); };
  const double t = std::clamp(temp_degc, tmin_degc, tmax_degc);
  const double tc = std::clamp(cal_temp_degc, tmin_degc, tmax_degc);
  if (!(tmid > 0)) return Vec3::Zero();  // the firmware skips the correction then
  return p(t - tmid) - p(tc - tmid);
}

namespace {

// Lag-1 autocorrelation of residuals in time order: neighbouring blocks that move together
// carry less information than their count says (AR(1) variance factor (1+ρ)/(1−ρ)).
double correlation_factor(const Eigen::MatrixXd& r) {
  double worst = 1;
  for (int a = 0; a < r.cols(); ++a) {
    double num = 0, den = 0;
    for (int i = 0; i < r.rows(); ++i) {
      den += r(i, a) * r(i, a);
      if (i > 0) num += r(i, a) * r(i - 1, a);
    }
    const double rho = den > 0 ? std::clamp(num / den, 0.0, 0.96) : 0;
    worst = std::max(worst, (1 + rho) / (1 - rho));
  }
  return worst;
}

}  // namespace

Expected<ThermalResult> fit_thermal_blocks(const std::vector<ThermalBlock>& blocks, int axes, int order, bool per_group,
                                           double min_span_degc, std::optional<double> zero_at_degc) {
  if (order < 1 || axes < 1 || axes > 3) return make_error(ErrorCode::kInvalidArgument, "thermal fit: order >= 1 and 1..3 axes");
  int groups = 1;
  for (const ThermalBlock& b : blocks) groups = std::max(groups, per_group ? b.group + 1 : 1);
  const int n = static_cast<int>(blocks.size()), p = groups + order;
  if (n < p + 3)
    return make_error(ErrorCode::kInsufficientData,
                      fmt::format("{} still blocks, at least {} needed for a order-{} fit{}", n, p + 3, order,
                                  groups > 1 ? fmt::format(" with {} orientations", groups) : std::string()));
  double tmin = blocks[0].temp_degc, tmax = tmin;
  for (const ThermalBlock& b : blocks) tmin = std::min(tmin, b.temp_degc), tmax = std::max(tmax, b.temp_degc);
  if (tmax - tmin < min_span_degc)
    return make_error(ErrorCode::kInsufficientData,
                      fmt::format("the still data spans {:.1f} to {:.1f} degC ({:.1f} degC); at least {:.1f} degC are needed", tmin,
                                  tmax, tmax - tmin, min_span_degc));
  ThermalResult r;
  r.poly.tmin_degc = tmin, r.poly.tmax_degc = tmax, r.poly.tref_degc = 0.5 * (tmin + tmax);
  const double half = 0.5 * (tmax - tmin);
  // Columns: one intercept per group, then u^k with u = (T − tref)/half in [−1, 1] (conditioning).
  Eigen::MatrixXd X = Eigen::MatrixXd::Zero(n, p), Y(n, axes);
  Eigen::VectorXd w(n);
  for (int i = 0; i < n; ++i) {
    const ThermalBlock& b = blocks[static_cast<std::size_t>(i)];
    w(i) = std::sqrt(static_cast<double>(std::max<std::size_t>(b.samples, 1)));
    X(i, per_group ? b.group : 0) = 1;
    const double u = (b.temp_degc - r.poly.tref_degc) / half;
    double uk = 1;
    for (int k = 1; k <= order; ++k) X(i, groups + k - 1) = (uk *= u);
    for (int a = 0; a < axes; ++a) Y(i, a) = b.mean(a);
  }
  const Eigen::MatrixXd Xw = w.asDiagonal() * X;
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(Xw);
  if (qr.rank() < p)
    return make_error(ErrorCode::kInsufficientData, "thermal fit: the temperatures do not determine the polynomial (rank deficient)",
                      ErrorCause::kRankDeficient);
  const Eigen::MatrixXd beta = qr.solve(w.asDiagonal() * Y);
  const Eigen::MatrixXd res = Y - X * beta, res_w = w.asDiagonal() * res;
  const Eigen::MatrixXd XtWX_inv = (Xw.transpose() * Xw).inverse();
  const double inflate = correlation_factor(res);
  r.poly.coeff = Eigen::MatrixXd::Zero(axes, order + 1);
  r.sigma = Eigen::MatrixXd::Zero(axes, order + 1);
  r.residual_rms.assign(static_cast<std::size_t>(axes), 0);
  for (int a = 0; a < axes; ++a) {
    const double s2 = res_w.col(a).squaredNorm() / (n - p) * inflate;
    const Eigen::MatrixXd cov = s2 * XtWX_inv;
    r.residual_rms[static_cast<std::size_t>(a)] = std::sqrt(res.col(a).squaredNorm() / n);
    // The constant: the intercept (one group, no zero asked), else the value that makes the
    // offset vanish at zero_at (the temperature the existing calibration was made at).
    const bool own_zero = zero_at_degc.has_value() || groups > 1;
    const double u0 = ((zero_at_degc ? std::clamp(*zero_at_degc, tmin, tmax) : r.poly.tref_degc) - r.poly.tref_degc) / half;
    Eigen::VectorXd j = Eigen::VectorXd::Zero(p);
    if (own_zero) {
      double uk = 1;
      for (int k = 1; k <= order; ++k) j(groups + k - 1) = -(uk *= u0);
    } else {
      j(0) = 1;
    }
    r.poly.coeff(a, 0) = j.dot(beta.col(a));
    r.sigma(a, 0) = std::sqrt(std::max(0.0, j.dot(cov * j)));
    for (int k = 1; k <= order; ++k) {
      const double scale = std::pow(half, -k);
      r.poly.coeff(a, k) = beta(groups + k - 1, a) * scale;
      r.sigma(a, k) = std::sqrt(cov(groups + k - 1, groups + k - 1)) * scale;
    }
  }
  r.blocks = blocks;
  r.orientations = groups;
  return r;
}

}  // namespace imucal
