#pragma once
// A simulated flight written as ArduPilot logs it: PARM, the attitude (ATT in degrees, AHR2 and
// the EKF's XKF1/NKF1/XKQ/NKQ), BAT (amperes), CTUN (throttle), MAG (corrected in whole
// milligauss with OfsX/Y/Z; here no onboard calibration, offsets 0) and GPS (GWk/GMS,
// Lat/Lng/Alt) at the place and date whose WMM vector the flight used; or as PX4 logs it (ULog).

#include <cstdint>
#include <string>

#include "flight.hpp"

namespace imucal::sim {

struct FlightPlace {
  double lat_deg = -35.3632, lon_deg = 149.1652, alt_m = 584;  ///< Canberra
  std::int64_t utc_us = 1448064000LL * 1000000;                ///< 2015-11-21
};

std::string flight_dataflash(const FlightRecording& r, const FlightPlace& place);

/// The same flight as PX4 logs it: sensor_mag (raw, gauss), vehicle_attitude (the first attitude
/// message's estimate), battery_status or, when the interference follows the throttle,
/// actuator_motors (a quad about the throttle), and vehicle_gps_position with time_utc_usec.
std::string flight_ulog(const FlightRecording& r, const FlightPlace& place);

/// The truth as JSON: parameter names, values, the lag.
std::string flight_truth_json(const FlightRecording& r);

}  // namespace imucal::sim
