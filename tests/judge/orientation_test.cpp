#include <gtest/gtest.h>

#include "imucal/imucal.hpp"

namespace imucal {
namespace {

TEST(Orientation, LabelsTheCoursePoses) {
  for (const Pose& p : course_poses()) EXPECT_EQ(label_pose(9.8 * p.direction), p.name);
  EXPECT_EQ(label_pose(Vec3(1, 1, 1)), "other");
  EXPECT_EQ(course_poses().size(), 10u);
}

TEST(Orientation, PitchAndRollFollowAerospaceSigns) {
  double pitch = 0, roll = 0;
  const double s = std::sqrt(0.5) * 9.8;
  pitch_roll_deg(Vec3(0, 0, -9.8), &pitch, &roll);
  EXPECT_NEAR(pitch, 0, 1e-12);
  EXPECT_NEAR(roll, 0, 1e-12);
  pitch_roll_deg(Vec3(-s, 0, -s), &pitch, &roll);  // nose down 45
  EXPECT_NEAR(pitch, -45, 1e-9);
  pitch_roll_deg(Vec3(0, -s, -s), &pitch, &roll);  // right side down 45
  EXPECT_NEAR(roll, 45, 1e-9);
}

TEST(Orientation, CountsDistinctDirections) {
  std::vector<Vec3> d = {Vec3(0, 0, 1), Vec3(0, 0.01, 1), Vec3(1, 0, 0), Vec3(0, 1, 0)};
  EXPECT_EQ(count_distinct_directions(d, 15), 3);
}

}  // namespace
}  // namespace imucal
