#include "imucal/orientation.hpp"

#include <cmath>

namespace imucal {

const std::vector<Pose>& course_poses() {
  static const std::vector<Pose> poses = [] {
    const double s = std::sqrt(0.5);
    return std::vector<Pose>{
        {"up", "level, right side up", Vec3(0, 0, -1)},
        {"down", "upside down", Vec3(0, 0, 1)},
        {"left", "on its left side (roll -90)", Vec3(0, 1, 0)},
        {"right", "on its right side (roll +90)", Vec3(0, -1, 0)},
        {"forward", "nose down (pitch -90)", Vec3(-1, 0, 0)},
        {"backward", "nose up (pitch +90)", Vec3(1, 0, 0)},
        {"45_left", "tilted 45 deg to the left", Vec3(0, s, -s)},
        {"45_right", "tilted 45 deg to the right", Vec3(0, -s, -s)},
        {"45_forward", "tilted 45 deg nose down", Vec3(-s, 0, -s)},
        {"45_backward", "tilted 45 deg nose up", Vec3(s, 0, -s)},
    };
  }();
  return poses;
}

std::string label_pose(const Vec3& f, double max_angle_deg) {
  const double n = f.norm();
  if (!(n > 0)) return "other";
  const Vec3 u = f / n;
  const double cos_lim = std::cos(max_angle_deg * M_PI / 180.0);
  double best = -2;
  std::string name = "other";
  for (const Pose& p : course_poses()) {
    const double c = u.dot(p.direction);
    if (c > best) best = c, name = p.name;
  }
  return best >= cos_lim ? name : "other";
}

void pitch_roll_deg(const Vec3& f, double* pitch_deg, double* roll_deg) {
  // Level reads (0, 0, −g): pitch up reads +x, roll right reads −y.
  *pitch_deg = std::atan2(f.x(), std::hypot(f.y(), f.z())) * 180.0 / M_PI;
  *roll_deg = std::atan2(-f.y(), -f.z()) * 180.0 / M_PI;
}

int count_distinct_directions(std::span<const Vec3> dirs, double min_sep_deg) {
  const double cos_lim = std::cos(min_sep_deg * M_PI / 180.0);
  std::vector<Vec3> centres;
  for (const Vec3& d : dirs) {
    const double n = d.norm();
    if (!(n > 0)) continue;
    const Vec3 u = d / n;
    bool near = false;
    for (const Vec3& c : centres) near = near || u.dot(c) > cos_lim;
    if (!near) centres.push_back(u);
  }
  return static_cast<int>(centres.size());
}

}  // namespace imucal
