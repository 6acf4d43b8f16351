#include "imucal/static_detector.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace imucal {

bool StaticOptions::is_valid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(window_s > 0)) return fail("window_s must be positive");
  if (!(min_hold_s >= 0)) return fail("min_hold_s must not be negative");
  if (!(variance_factor > 1)) return fail("variance_factor must exceed 1");
  if (!(max_drift_deg > 0)) return fail("max_drift_deg must be positive");
  if (!(gyro_sigma_factor > 0)) return fail("gyro_sigma_factor must be positive");
  return true;
}

namespace {

// Windowed mean and total variance (sum over axes) of centred windows of w samples.
// Prefix sums in long double: raw counts near 33000 would lose the variance in double.
struct Windows {
  std::vector<double> var;   // +inf where the window does not fit
  std::vector<Vec3> mean;
};

Windows window_stats(std::span<const Sample> s, std::size_t w) {
  const std::size_t n = s.size();
  Windows out;
  out.var.assign(n, INFINITY);
  out.mean.assign(n, Vec3::Zero());
  if (n < w || w < 2) return out;
  // Sliding sums of (x − ref), ref = the window's first sample at the last refresh, so raw
  // counts near 33000 keep their variance; refreshed exactly every 4096 steps so rounding
  // cannot accumulate.
  const std::size_t h = w / 2;
  Vec3 ref = s[0].value, sum = Vec3::Zero(), sq = Vec3::Zero();
  auto refresh = [&](std::size_t lo) {
    ref = s[lo].value;
    sum.setZero();
    sq.setZero();
    for (std::size_t q = lo; q < lo + w; ++q) {
      const Vec3 d = s[q].value - ref;
      sum += d;
      sq += d.cwiseProduct(d);
    }
  };
  refresh(0);
  const double inv_w = 1.0 / static_cast<double>(w);
  const double bessel = static_cast<double>(w) / static_cast<double>(w - 1);
  for (std::size_t lo = 0;; ++lo) {
    const std::size_t c = lo + h;
    const Vec3 m = sum * inv_w;
    const Vec3 v = (sq * inv_w - m.cwiseProduct(m)).cwiseMax(0.0);
    out.var[c] = v.sum() * bessel;
    out.mean[c] = m + ref;
    if (lo + w >= n) break;
    if ((lo + 1) % 4096 == 0) {
      refresh(lo + 1);
    } else {
      const Vec3 d_out = s[lo].value - ref, d_in = s[lo + w].value - ref;
      sum += d_in - d_out;
      sq += d_in.cwiseProduct(d_in) - d_out.cwiseProduct(d_out);
    }
  }
  return out;
}

// The noise floor: the k-th smallest window variance, k = min(5 % of windows, 3 s of
// windows). Still time can be a tiny part of a long recording (10 holds in hours of tumble),
// so a plain percentile would land in the motion.
double floor_of(std::vector<double> v, std::size_t three_seconds) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return INFINITY;
  const std::size_t k = std::min(v.size() - 1, std::min(v.size() / 20, three_seconds));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

double percentile(std::vector<double> v, double q) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return INFINITY;
  auto it = v.begin() + static_cast<std::ptrdiff_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), it, v.end());
  return *it;
}

double median_dt_s(std::span<const Sample> s) {
  std::vector<double> dt;
  for (std::size_t i = 1; i < s.size(); ++i) dt.push_back(static_cast<double>(s[i].t_us - s[i - 1].t_us));
  if (dt.empty()) return 0;
  auto mid = dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2);
  std::nth_element(dt.begin(), mid, dt.end());
  return *mid * 1e-6;
}

}  // namespace

StaticDetection detect_static(std::span<const Sample> accel, std::span<const Sample> gyro,
                              const StaticOptions& options) {
  StaticDetection det;
  const std::size_t n = accel.size();
  if (n < 5) return det;
  const double dt = median_dt_s(accel);
  const std::size_t w = dt > 0 ? std::max<std::size_t>(5, static_cast<std::size_t>(std::lround(options.window_s / dt)))
                               : std::min<std::size_t>(n, 50);
  det.window_samples = w;
  const Windows aw = window_stats(accel, w);
  det.noise_floor = floor_of(aw.var, 3 * w);
  det.threshold = options.variance_factor * det.noise_floor;
  std::vector<char> still(n, 0);
  for (std::size_t i = 0; i < n; ++i) still[i] = aw.var[i] < det.threshold;

  // Gyro: still also needs a low gyro variance and a mean rate near the bias.
  std::vector<char> gyro_moving(n, 0);
  if (gyro.size() >= w) {
    const Windows gw = window_stats(gyro, w);
    const double gfloor = floor_of(gw.var, 3 * w);
    std::vector<std::size_t> nearest(n);
    std::size_t j = 0;
    for (std::size_t i = 0; i < n; ++i) {
      while (j + 1 < gyro.size() &&
             std::llabs(gyro[j + 1].t_us - accel[i].t_us) <= std::llabs(gyro[j].t_us - accel[i].t_us)) {
        ++j;
      }
      nearest[i] = j;
    }
    // Bias: per-axis median of gyro window means where the accelerometer is still.
    Vec3 bias = Vec3::Zero();
    for (int a = 0; a < 3; ++a) {
      std::vector<double> m;
      for (std::size_t i = 0; i < n; ++i)
        if (still[i] && std::isfinite(gw.var[nearest[i]])) m.push_back(gw.mean[nearest[i]](a));
      bias(a) = m.empty() ? 0.0 : percentile(m, 0.5);
    }
    const double rate_limit = options.gyro_sigma_factor * std::sqrt(gfloor / static_cast<double>(w));
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t g = nearest[i];
      const bool ok = gw.var[g] < options.variance_factor * gfloor &&
                      (gw.mean[g] - bias).norm() < rate_limit;
      gyro_moving[i] = !ok;
    }
  }

  // Scale of the readings (about g in the data's own units) for the absolute drift allowance:
  // half the per-axis range of still-window means.
  double half_range = 0;
  {
    Vec3 lo = Vec3::Constant(INFINITY), hi = Vec3::Constant(-INFINITY);
    for (std::size_t i = 0; i < n; ++i) {
      if (!still[i]) continue;
      lo = lo.cwiseMin(aw.mean[i]);
      hi = hi.cwiseMax(aw.mean[i]);
    }
    if (lo.allFinite()) half_range = ((hi - lo) / 2).maxCoeff();
  }
  const double sin_drift = std::sin(options.max_drift_deg * M_PI / 180.0);

  // Quarter-means drift check of one candidate hold.
  auto drifts = [&](std::size_t a, std::size_t b) {
    const std::size_t len = b - a + 1, qn = std::max<std::size_t>(1, len / 4);
    Vec3 m1 = Vec3::Zero(), m4 = Vec3::Zero();
    for (std::size_t q = 0; q < qn; ++q) {
      m1 += accel[a + q].value;
      m4 += accel[b - q].value;
    }
    m1 /= static_cast<double>(qn);
    m4 /= static_cast<double>(qn);
    const double noise = std::sqrt(2.0 * det.noise_floor / static_cast<double>(qn));
    return (m4 - m1).norm() > std::max(6.0 * noise, half_range * sin_drift);
  };
  auto consider = [&](std::size_t a, std::size_t b) {
    const double dur_s = static_cast<double>(accel[b].t_us - accel[a].t_us) * 1e-6;
    if (dur_s < options.min_hold_s || b - a + 1 < 8) {
      ++det.rejected_short;
      return;
    }
    std::size_t moving = 0;
    for (std::size_t q = a; q <= b; ++q) moving += gyro_moving[q] ? 1 : 0;
    // Allow isolated gyro blips (a tap on the table); reject a run that turns.
    if (moving * 10 > (b - a + 1)) {
      ++det.rejected_gyro;
      return;
    }
    if (drifts(a, b)) {
      ++det.rejected_drift;
      return;
    }
    det.intervals.push_back(StaticInterval{a, b, accel[a].t_us, accel[b].t_us});
  };

  // A low-variance run may hold a pose, then turn slowly, then hold another: cut it where
  // the block means leave the segment's first block by more than the drift allowance.
  const std::size_t block = std::max<std::size_t>(8, w / 4);
  std::size_t i = 0;
  while (i < n) {
    if (!still[i]) {
      ++i;
      continue;
    }
    std::size_t k = i;
    while (k + 1 < n && still[k + 1]) ++k;
    const std::size_t a = i, b = k;
    i = k + 1;
    auto block_mean = [&](std::size_t from) {
      Vec3 m = Vec3::Zero();
      const std::size_t to = std::min(b, from + block - 1);
      for (std::size_t q = from; q <= to; ++q) m += accel[q].value;
      return Vec3(m / static_cast<double>(to - from + 1));
    };
    const double noise_block = std::sqrt(2.0 * det.noise_floor / static_cast<double>(block));
    const double allowed = std::max(6.0 * noise_block, half_range * sin_drift);
    std::size_t seg = a;
    Vec3 ref = block_mean(a);
    for (std::size_t q = a + block; q + block - 1 <= b; q += block) {
      if ((block_mean(q) - ref).norm() > allowed) {
        consider(seg, q - 1);
        seg = q;
        ref = block_mean(q);
      }
    }
    consider(seg, b);
  }
  return det;
}

}  // namespace imucal
