#pragma once
/// @file orientation.hpp
/// The course's ten poses, labelling of feature points, pitch and roll.
///
/// Frame: FRD body frame (x forward, y right, z down). A still accelerometer reads the
/// upward specific force, so level and upright reads (0, 0, −g).

#include <string>
#include <span>
#include <vector>

#include "imucal/export.hpp"
#include "imucal/types.hpp"

namespace imucal {

/// One of the course's ten orientations, with the unit specific-force direction it reads.
struct Pose {
  std::string name;   ///< "up", "down", "left", "right", "forward", "backward", "45_left", ...
  std::string words;  ///< how to tell a user: "level, right side up"
  Vec3 direction;     ///< unit vector an ideal accelerometer reads in this pose
};

/// The course's ten poses in the course's order (up, down, left, right, forward, backward,
/// 45° left, 45° right, 45° forward, 45° backward).
IMUCAL_EXPORT const std::vector<Pose>& course_poses();

/// Name of the nearest course pose within `max_angle_deg`, else "other".
IMUCAL_EXPORT std::string label_pose(const Vec3& specific_force, double max_angle_deg = 20.0);

/// Pitch and roll (degrees) implied by a calibrated still accelerometer reading (FRD).
IMUCAL_EXPORT void pitch_roll_deg(const Vec3& specific_force, double* pitch_deg, double* roll_deg);

/// Number of clusters of directions at least `min_separation_deg` apart (greedy clustering):
/// how many distinct orientations a set of readings covers.
IMUCAL_EXPORT int count_distinct_directions(std::span<const Vec3> directions,
                                            double min_separation_deg = 15.0);

}  // namespace imucal
