// Sensor-rotation enum (PX4 rotation.h, ArduPilot rotations.h and MAVLink MAV_SENSOR_ORIENTATION
// share numbers 0..40) as roll, pitch, yaw in degrees; R = Rz(yaw)·Ry(pitch)·Rx(roll).
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <string>

#include "imucal/firmware_params.hpp"

namespace imucal {

namespace {
struct Rpy {
  double roll, pitch, yaw;
};
constexpr std::array<Rpy, 41> kRotations = {{
    {0, 0, 0},     {0, 0, 45},    {0, 0, 90},    {0, 0, 135},   {0, 0, 180},   {0, 0, 225},
    {0, 0, 270},   {0, 0, 315},   {180, 0, 0},   {180, 0, 45},  {180, 0, 90},  {180, 0, 135},
    {0, 180, 0},   {180, 0, 225}, {180, 0, 270}, {180, 0, 315}, {90, 0, 0},    {90, 0, 45},
    {90, 0, 90},   {90, 0, 135},  {270, 0, 0},   {270, 0, 45},  {270, 0, 90},  {270, 0, 135},
    {0, 90, 0},    {0, 270, 0},   {0, 180, 90},  {0, 180, 270}, {90, 90, 0},   {180, 90, 0},
    {270, 90, 0},  {90, 180, 0},  {270, 180, 0}, {90, 270, 0},  {180, 270, 0}, {270, 270, 0},
    {90, 180, 90}, {90, 0, 270},  {90, 68, 293}, {0, 315, 0},   {90, 315, 0},
}};
}  // namespace

Mat3 euler_deg(double roll, double pitch, double yaw) {
  const double d = M_PI / 180.0;
  return (Eigen::AngleAxisd(yaw * d, Vec3::UnitZ()) * Eigen::AngleAxisd(pitch * d, Vec3::UnitY()) *
          Eigen::AngleAxisd(roll * d, Vec3::UnitX()))
      .toRotationMatrix();
}

Expected<Mat3> rotation_from_enum(int value) {
  if (value < 0 || value >= static_cast<int>(kRotations.size())) {
    return make_error(ErrorCode::kUnsupported,
                      "sensor rotation " + std::to_string(value) +
                          " is not supported (known: 0..40; custom rotations 100+ are not)");
  }
  const Rpy& r = kRotations[static_cast<std::size_t>(value)];
  Mat3 R = euler_deg(r.roll, r.pitch, r.yaw);
  // Snap the exact 90° multiples: cos(90°) is 6e-17, not 0.
  for (int i = 0; i < 9; ++i)
    if (std::abs(R.data()[i]) < 1e-12) R.data()[i] = 0;
  return R;
}

}  // namespace imucal
