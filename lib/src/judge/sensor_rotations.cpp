// ArduPilot's sensor rotations (AP_Math rotations.h; the numbers COMPASS_ORIENTn and
// AHRS_ORIENTATION take), as Euler angles: v_body = Rz(yaw)·Ry(pitch)·Rx(roll)·v_sensor.

#include <Eigen/Geometry>
#include <array>

#include "imucal/compass_check.hpp"

namespace imucal {

namespace {

constexpr std::array<SensorRotation, 44> kRotations{{
    {0, "ROTATION_NONE", 0, 0, 0},
    {1, "ROTATION_YAW_45", 0, 0, 45},
    {2, "ROTATION_YAW_90", 0, 0, 90},
    {3, "ROTATION_YAW_135", 0, 0, 135},
    {4, "ROTATION_YAW_180", 0, 0, 180},
    {5, "ROTATION_YAW_225", 0, 0, 225},
    {6, "ROTATION_YAW_270", 0, 0, 270},
    {7, "ROTATION_YAW_315", 0, 0, 315},
    {8, "ROTATION_ROLL_180", 180, 0, 0},
    {9, "ROTATION_ROLL_180_YAW_45", 180, 0, 45},
    {10, "ROTATION_ROLL_180_YAW_90", 180, 0, 90},
    {11, "ROTATION_ROLL_180_YAW_135", 180, 0, 135},
    {12, "ROTATION_PITCH_180", 0, 180, 0},
    {13, "ROTATION_ROLL_180_YAW_225", 180, 0, 225},
    {14, "ROTATION_ROLL_180_YAW_270", 180, 0, 270},
    {15, "ROTATION_ROLL_180_YAW_315", 180, 0, 315},
    {16, "ROTATION_ROLL_90", 90, 0, 0},
    {17, "ROTATION_ROLL_90_YAW_45", 90, 0, 45},
    {18, "ROTATION_ROLL_90_YAW_90", 90, 0, 90},
    {19, "ROTATION_ROLL_90_YAW_135", 90, 0, 135},
    {20, "ROTATION_ROLL_270", 270, 0, 0},
    {21, "ROTATION_ROLL_270_YAW_45", 270, 0, 45},
    {22, "ROTATION_ROLL_270_YAW_90", 270, 0, 90},
    {23, "ROTATION_ROLL_270_YAW_135", 270, 0, 135},
    {24, "ROTATION_PITCH_90", 0, 90, 0},
    {25, "ROTATION_PITCH_270", 0, 270, 0},
    {26, "ROTATION_PITCH_180_YAW_90", 0, 180, 90},
    {27, "ROTATION_PITCH_180_YAW_270", 0, 180, 270},
    {28, "ROTATION_ROLL_90_PITCH_90", 90, 90, 0},
    {29, "ROTATION_ROLL_180_PITCH_90", 180, 90, 0},
    {30, "ROTATION_ROLL_270_PITCH_90", 270, 90, 0},
    {31, "ROTATION_ROLL_90_PITCH_180", 90, 180, 0},
    {32, "ROTATION_ROLL_270_PITCH_180", 270, 180, 0},
    {33, "ROTATION_ROLL_90_PITCH_270", 90, 270, 0},
    {34, "ROTATION_ROLL_180_PITCH_270", 180, 270, 0},
    {35, "ROTATION_ROLL_270_PITCH_270", 270, 270, 0},
    {36, "ROTATION_ROLL_90_PITCH_180_YAW_90", 90, 180, 90},
    {37, "ROTATION_ROLL_90_YAW_270", 90, 0, 270},
    {38, "ROTATION_ROLL_90_PITCH_68_YAW_293", 90, 68.8, 293.3},
    {39, "ROTATION_PITCH_315", 0, 315, 0},
    {40, "ROTATION_ROLL_90_PITCH_315", 90, 315, 0},
    {41, "ROTATION_PITCH_7", 0, 7, 0},
    {42, "ROTATION_ROLL_45", 45, 0, 0},
    {43, "ROTATION_ROLL_315", 315, 0, 0},
}};

}  // namespace

Mat3 SensorRotation::matrix() const {
  constexpr double kDeg = M_PI / 180;
  using Eigen::AngleAxisd;
  Mat3 m = (AngleAxisd(yaw_deg * kDeg, Vec3::UnitZ()) * AngleAxisd(pitch_deg * kDeg, Vec3::UnitY()) *
            AngleAxisd(roll_deg * kDeg, Vec3::UnitX()))
               .toRotationMatrix();
  // Right angles give exact 0/±1 entries, so equal rotations compare equal.
  for (int i = 0; i < 9; ++i)
    if (std::abs(m.data()[i]) < 1e-12) m.data()[i] = 0;
  return m;
}

std::span<const SensorRotation> ardupilot_rotations() { return kRotations; }

const SensorRotation* ardupilot_rotation(int id) {
  for (const SensorRotation& r : kRotations)
    if (r.id == id) return &r;
  return nullptr;
}

const SensorRotation* ardupilot_rotation_of(const Mat3& m) {
  for (const SensorRotation& r : kRotations)
    if ((r.matrix() - m).norm() < 1e-3) return &r;
  return nullptr;
}

}  // namespace imucal
