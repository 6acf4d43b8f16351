#pragma once
/// @file flight_samples.hpp
/// What a flight log holds beside the sensors: the vehicle's attitude, its battery current and
/// its throttle (readers push them through SampleSink; the flight calibration of the compass
/// uses them).

#include <cstdint>
#include <string_view>
#include <Eigen/Geometry>

namespace imucal {

/// The vehicle's attitude at one time: the rotation taking body-frame vectors into NED.
struct AttitudeSample {
  std::int64_t t_us = 0;
  Eigen::Quaterniond body_to_ned = Eigen::Quaterniond::Identity();
  /// The log message it came from ("XKQ", "NKF1", "ATT", "AHR2", "vehicle_attitude"; a string
  /// literal): a log holding several estimates keeps one (attitude_source_rank).
  std::string_view source;
};

/// Preference among a log's attitude estimates, lower is better: the EKF's own (quaternion, then
/// Euler angles; EKF3 before EKF2), then ATT (the EKF's output as the controllers saw it), then
/// MAVLink's ATTITUDE_QUATERNION and ATTITUDE (the same output streamed; the quaternion has no
/// gimbal lock), then AHR2 (the backup DCM), then anything else.
inline int attitude_source_rank(std::string_view s) {
  constexpr std::string_view order[] = {"vehicle_attitude", "XKQ", "XKQ1", "NKQ", "NKQ1", "XKF1", "NKF1", "EKF1", "ATT",
                                        "ATTITUDE_QUATERNION", "ATTITUDE", "AHR2"};
  for (int i = 0; i < static_cast<int>(std::size(order)); ++i)
    if (s == order[i]) return i;
  return static_cast<int>(std::size(order));
}

/// Battery current at one time.
struct CurrentSample {
  std::int64_t t_us = 0;
  double current_a = 0;
};

/// The motors' throttle at one time, 0 (idle) .. 1 (full): ArduPilot CTUN ThO, PX4 the mean of
/// actuator_motors. The interference term's variable when no current is logged.
struct ThrottleSample {
  std::int64_t t_us = 0;
  double throttle = 0;
};

}  // namespace imucal
