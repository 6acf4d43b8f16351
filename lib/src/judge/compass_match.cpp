// Time matching and ArduPilot's per-sample figures for the compass check.

#include "judge/compass_match.hpp"

#include <algorithm>
#include <cmath>

#include "detail/robust_stats.hpp"
#include "fit/flight_mag_data.hpp"

namespace imucal::detail {

std::vector<std::pair<std::size_t, std::size_t>> match_times(std::span<const Sample> a, std::span<const Sample> b,
                                                             std::int64_t max_gap_us, std::size_t max_pairs) {
  std::vector<std::pair<std::size_t, std::size_t>> out;
  if (a.empty() || b.empty()) return out;
  const std::size_t stride = subsample_stride(a.size(), max_pairs);
  std::size_t j = 0;
  for (std::size_t i = 0; i < a.size(); i += stride) {
    const std::int64_t t = a[i].t_us;
    while (j + 1 < b.size() && std::llabs(b[j + 1].t_us - t) <= std::llabs(b[j].t_us - t)) ++j;
    if (std::llabs(b[j].t_us - t) <= max_gap_us) out.emplace_back(i, j);
  }
  return out;
}

std::vector<Vec3> reference_vectors(std::span<const Sample> a, const CompassReference& ref, const AttitudeTrack& track, double lag_s,
                                    std::size_t max_points, std::vector<std::size_t>* index) {
  std::vector<Vec3> out;
  index->clear();
  if (track.empty() || a.empty()) return out;
  const std::size_t stride = subsample_stride(a.size(), max_points);
  std::size_t hint = 0;
  for (std::size_t i = 0; i < a.size(); i += stride) {
    const double t = static_cast<double>(a[i].t_us) - lag_s * 1e6;
    if (t < track.first_us() || t > track.last_us()) continue;
    out.push_back(track.at(t, &hint).conjugate() * ref.field_ned_gauss);
    index->push_back(i);
  }
  return out;
}

PairFigures pair_figures(const Vec3& a, const Vec3& b) {
  constexpr double kDeg = 180 / M_PI;
  const double na = a.norm(), nb = b.norm();
  const double xyz = na > 0 && nb > 0 ? std::acos(std::clamp(a.dot(b) / (na * nb), -1.0, 1.0)) * kDeg : 180.0;
  const Eigen::Vector2d a2(a.x(), a.y()), b2(b.x(), b.y());
  const double ha = a2.norm(), hb = b2.norm();
  const double xy = ha > 0 && hb > 0 ? std::acos(std::clamp(a2.dot(b2) / (ha * hb), -1.0, 1.0)) * kDeg : 180.0;
  return {xyz, xy, (a2 - b2).norm()};
}

}  // namespace imucal::detail
