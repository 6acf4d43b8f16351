// Still spans of a warm-up. The hold detector is for poses: it splits a hold whose reading moves,
// and a warm-up's reading does move (the offset drifts with temperature). Here a one-second
// window is still when its scatter is near the recording's quietest windows (and within what a
// resting sensor shows in absolute terms), and its mean did not jump from the last window's.
#include <algorithm>
#include <cmath>

#include "detail/robust_stats.hpp"
#include "thermal/thermal_parts.hpp"

namespace imucal::detail {

namespace {

struct Window {
  std::int64_t t0_us = 0, t1_us = 0;
  std::size_t n = 0;
  Vec3 mean = Vec3::Zero();
  double sd = 0;  ///< RMS over the axes of the per-axis standard deviation
};

std::vector<Window> windows_of(std::span<const Sample> v, std::int64_t window_us) {
  std::vector<Window> out;
  std::size_t i = 0;
  while (i < v.size()) {
    Window w;
    w.t0_us = v[i].t_us;
    Vec3 sum = Vec3::Zero(), sq = Vec3::Zero();
    const Vec3 ref = v[i].value;
    for (; i < v.size() && us_between(w.t0_us, v[i].t_us) < static_cast<double>(window_us); ++i, ++w.n) {
      const Vec3 d = v[i].value - ref;
      sum += d, sq += d.cwiseProduct(d);
      w.t1_us = v[i].t_us;
    }
    const double n = static_cast<double>(w.n);
    w.mean = ref + sum / n;
    const Vec3 var = (sq / n - (sum / n).cwiseProduct(sum / n)).cwiseMax(0.0);
    w.sd = std::sqrt(var.sum() / 3);
    out.push_back(w);
  }
  return out;
}

double floor_of(const std::vector<Window>& w) {
  std::vector<double> sd;
  for (const Window& x : w) sd.push_back(x.sd);
  return percentile_inplace(sd, 0.05);
}

}  // namespace

WarmupStill warmup_still_spans(std::span<const Sample> accel, std::span<const Sample> gyro) {
  WarmupStill out;
  if (accel.size() < 20) return out;
  const double g_norm = accel[accel.size() / 2].value.norm();
  const bool si_units = g_norm > 5 && g_norm < 15;  // m/s² and rad/s, not raw counts
  const std::int64_t window_us = 1000000;
  const std::vector<Window> wa = windows_of(accel, window_us), wg = windows_of(gyro, window_us);
  // A resting IMU: a few hundredths of m/s² and a few tenths of deg/s at most, whatever the floor.
  const double accel_limit = std::max(4 * floor_of(wa), si_units ? 0.02 : 0.0);
  const double gyro_limit = wg.empty() ? 0 : std::max(4 * floor_of(wg), si_units ? 0.005 : 0.0);
  const double floor_a = floor_of(wa);
  std::vector<bool> still(wa.size(), false);
  std::size_t g = 0;
  for (std::size_t k = 0; k < wa.size(); ++k) {
    bool ok = wa[k].n >= 5 && wa[k].sd <= accel_limit;
    if (ok && k > 0) {
      const double jump = (wa[k].mean - wa[k - 1].mean).norm();
      ok = jump <= 8 * std::max(floor_a, 1e-12) * std::sqrt(2.0 / static_cast<double>(wa[k].n)) + 1e-3 * wa[k].mean.norm();
    }
    while (g < wg.size() && wg[g].t1_us < wa[k].t0_us) ++g;
    for (std::size_t h = g; ok && h < wg.size() && wg[h].t0_us <= wa[k].t1_us; ++h) ok = wg[h].sd <= gyro_limit;
    still[k] = ok;
  }
  // A window next to a moving one may hold the move's start or end.
  std::vector<bool> keep = still;
  for (std::size_t k = 0; k < wa.size(); ++k)
    if (!still[k]) {
      if (k > 0) keep[k - 1] = false;
      if (k + 1 < wa.size()) keep[k + 1] = false;
    }
  double still_us = 0;
  for (std::size_t k = 0; k < wa.size(); ++k) {
    if (!keep[k]) continue;
    if (!out.spans_us.empty() && k > 0 && keep[k - 1]) out.spans_us.back().second = wa[k].t1_us;
    else out.spans_us.emplace_back(wa[k].t0_us, wa[k].t1_us);
    still_us += us_between(wa[k].t0_us, wa[k].t1_us);
  }
  const double total_us = us_between(accel.front().t_us, accel.back().t_us);
  out.fraction = total_us > 0 ? std::min(1.0, still_us / total_us) : 0;
  return out;
}

}  // namespace imucal::detail
