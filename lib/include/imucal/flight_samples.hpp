#pragma once
/// @file flight_samples.hpp
/// What a flight log holds beside the sensors: the vehicle's attitude and its battery current
/// (readers push them through SampleSink; the flight calibration of the compass uses them).

#include <cstdint>
#include <Eigen/Geometry>

namespace imucal {

/// The vehicle's attitude at one time: the rotation taking body-frame vectors into NED.
struct AttitudeSample {
  std::int64_t t_us = 0;
  Eigen::Quaterniond body_to_ned = Eigen::Quaterniond::Identity();
};

/// Battery current at one time.
struct CurrentSample {
  std::int64_t t_us = 0;
  double current_a = 0;
};

}  // namespace imucal
