// The hold detector: low-variance runs of the accelerometer, trimmed to their still core by
// the bias-removed gyro and the accelerometer's short means, split where the reading rotates.
#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "detail/hold_state.hpp"
#include "detail/robust_stats.hpp"

namespace imucal {
namespace {

// The median sample period, from at most 20 000 evenly spread intervals.
double median_dt_s(std::span<const Sample> s) {
  std::vector<double> dt;
  const std::size_t step = std::max<std::size_t>(1, s.size() / 20000);
  dt.reserve(s.size() / step + 1);
  for (std::size_t i = 1; i < s.size(); i += step) dt.push_back(static_cast<double>(s[i].t_us - s[i - 1].t_us));
  const double m = detail::median_inplace(dt);
  return std::isfinite(m) && m > 0 ? m * 1e-6 : 0;
}

}  // namespace

void HoldTracker::State::start(std::span<const Sample> accel, std::span<const Sample> gyro) {
  dt_s = median_dt_s(fixed_floors ? accel : accel.first(std::min<std::size_t>(accel.size(), 200)));
  w = dt_s > 0 ? std::max<std::size_t>(5, static_cast<std::size_t>(std::lround(o.window_s / dt_s)))
               : std::min<std::size_t>(accel.size(), 50);
  h = w / 2;
  accel_var.reset(w);
  det.window_samples = w;
  if (gyro.size() >= 20) start_gyro(gyro);
}

void HoldTracker::State::start_gyro(std::span<const Sample> gyro) {
  const double gdt = median_dt_s(fixed_floors ? gyro : gyro.first(std::min<std::size_t>(gyro.size(), 200)));
  wg = gdt > 0 ? std::max<std::size_t>(5, static_cast<std::size_t>(std::lround(o.window_s / gdt))) : 0;
  gyro_var.reset(wg);
}

void HoldTracker::State::extend(std::span<const Sample> accel, std::span<const Sample> gyro) {
  while (true) {
    const std::size_t c = accel_var.next_start() + h;
    const auto v = accel_var.next(accel);
    if (!v) break;
    if (var.size() <= c) var.resize(c + 1, NAN);
    var[c] = static_cast<float>(*v);
    accel_floor.add(*v);
  }
  if (wg == 0) return;
  gyro_means.extend(gyro);
  while (auto v = gyro_var.next(gyro)) gyro_floor.add(*v);
}

void HoldTracker::State::refresh_floors() {
  det.noise_floor = accel_floor.floor(3 * w);
  det.threshold = o.variance_factor * det.noise_floor;
  if (wg == 0 || gyro_floor.count() == 0) return;
  // Three cascaded boxes average about 1.6 times the longest one's samples.
  const double n_smooth = std::max(1.0, 1.6 * o.gyro_smooth_s / (o.window_s / static_cast<double>(wg)));
  det.gyro_noise_threshold = o.gyro_sigma_factor * std::sqrt(gyro_floor.floor(3 * wg) / n_smooth);
}

}  // namespace imucal
