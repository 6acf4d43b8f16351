#pragma once
// What a magnitude fit of averaged poses needs, said one way: the library's refusal and the live
// screen's count (they once said "needs >= 6 distinct orientations, got 5", "has 6 parameters and
// needs more than that many points, got 6" and "5 of at least 7 distinct poses held" for one fit).

#include <fmt/format.h>

#include <string>

#include "imucal/sensor_model.hpp"

namespace imucal::detail {

/// Poses closer than this count as one orientation.
constexpr double kDistinctPose_deg = 15.0;

/// "" when `points` averaged poses in `distinct` orientations can determine `m`; else the whole
/// requirement and what was got: "diag_k needs at least 7 points in at least 6 distinct
/// orientations, got 6 points in 5 (poses closer than 15 deg count once)".
inline std::string unmet_fit_needs(const SensorModel& m, std::size_t points, int distinct) {
  const std::size_t need_points = static_cast<std::size_t>(m.num_params()) + 1;  // one more than its parameters
  const int need_orientations = m.min_orientations();
  if (points >= need_points && distinct >= need_orientations) return {};
  return fmt::format("{} needs at least {} points in at least {} distinct orientations, got {} point{} in {} (poses closer than {:g} "
                     "deg count once)",
                     m.name(), need_points, need_orientations, points, points == 1 ? "" : "s", distinct, kDistinctPose_deg);
}

}  // namespace imucal::detail
