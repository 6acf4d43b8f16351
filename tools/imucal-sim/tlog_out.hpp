#pragma once
// A simulated recording as a PX4-style MAVLink telemetry log (what imucal-tui records).

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "imucal/types.hpp"

namespace imucal::sim {

/// HEARTBEAT (PX4) at 1 Hz, the parameter list (identity CAL_ACC0/CAL_MAG0: the samples are
/// streamed as they are), SCALED_IMU with PX4's int16 truncation, GPS_RAW_INT at 1 Hz when a
/// position (lat, lon deg, alt m) is given. Time-ordered accel/gyro/mag samples with equal counts, as simulate_recording
/// makes them.
std::string tlog_of(const std::vector<Sample>& samples, std::optional<std::array<double, 3>> gps_lat_lon_alt);

}  // namespace imucal::sim
