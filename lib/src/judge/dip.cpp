#include <algorithm>
#include <cmath>

#include "imucal/dip.hpp"

#include "imucal/calibrate.hpp"

namespace imucal {

std::optional<DipReport> measure_dip(const SensorResult& accel, const SensorResult& mag, std::span<const Sample> mv,
                                     const FirmwareCalibration* undo) {
  std::vector<double> ang;
  for (const PointReport& p : accel.points) {
    if (p.point.t_end_us <= p.point.t_begin_us) continue;
    Vec3 sum = Vec3::Zero();
    std::size_t n = 0;
    auto it = std::lower_bound(mv.begin(), mv.end(), p.point.t_begin_us, [](const Sample& s, std::int64_t t) { return s.t_us < t; });
    for (; it != mv.end() && it->t_us <= p.point.t_end_us; ++it, ++n) sum += undo ? undo->to_raw(it->value) : it->value;
    if (n < 3) continue;
    const Vec3 m = mag.calibration.apply(sum / static_cast<double>(n));
    ang.push_back(std::acos(std::clamp(m.normalized().dot(p.calibrated.normalized()), -1.0, 1.0)) * 180 / M_PI);
  }
  if (ang.size() < 3) return std::nullopt;
  DipReport d;
  d.poses = ang.size();
  for (double a : ang) d.mean_deg += a / static_cast<double>(ang.size());
  for (double a : ang) d.spread_deg += (a - d.mean_deg) * (a - d.mean_deg) / static_cast<double>(ang.size() - 1);
  d.spread_deg = std::sqrt(d.spread_deg);
  return d;
}

}  // namespace imucal
