#pragma once
// Time matching for the compass check: a compass's samples beside another's (the nearest one in
// time) or beside the WMM vector in the body frame, subsampled. Internal to the check.

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "fit/flight_mag_data.hpp"
#include "imucal/compass_check.hpp"

namespace imucal::detail {

/// check_compasses() with the reference's attitude track built once by the caller (null: built
/// here from reference->attitude).
CompassReport check_compasses(std::span<const CompassInput> compasses, const std::optional<CompassReference>& reference,
                              const AttitudeTrack* track, const std::string& firmware, const CompassThresholds& thresholds = {});

/// Index pairs (i in a, j in b) of samples at most `max_gap_us` apart, at most `max_pairs`,
/// spread evenly over a.
std::vector<std::pair<std::size_t, std::size_t>> match_times(std::span<const Sample> a, std::span<const Sample> b,
                                                             std::int64_t max_gap_us, std::size_t max_pairs);

/// For each sample of a (subsampled to max_points), the WMM vector in the body frame at the
/// sample's time minus lag_s (`track`: the reference's attitude); samples outside the attitude
/// span are skipped. `index` gets the sample each vector belongs to.
std::vector<Vec3> reference_vectors(std::span<const Sample> a, const CompassReference& ref, const AttitudeTrack& track, double lag_s,
                                    std::size_t max_points, std::vector<std::size_t>* index);

/// ArduPilot's three figures for one pair of vectors.
struct PairFigures {
  double xyz_angle_deg, xy_angle_deg, xy_length_diff_gauss;
};
PairFigures pair_figures(const Vec3& a, const Vec3& b);

}  // namespace imucal::detail
