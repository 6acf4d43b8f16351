#pragma once
/// @file gps_time.hpp
/// GPS time (week and time of week, as ArduPilot logs it) to UTC, and UTC to the fractional
/// year the magnetic model takes.

#include <cstdint>
#include <string>

#include "imucal/export.hpp"

namespace imucal {

/// UTC microseconds since 1970-01-01 of GPS week `week` (weeks since 1980-01-06, not taken
/// modulo 1024) and `ms_of_week`, with the leap seconds GPS time does not have; 0 when the
/// receiver had no time yet (week 0) or the values are out of range.
IMUCAL_EXPORT std::int64_t utc_us_from_gps(double week, double ms_of_week);

/// GPS time minus UTC at a UTC instant, in seconds (0 before 1981-07-01, 18 since 2017-01-01).
IMUCAL_EXPORT int gps_minus_utc_s(std::int64_t utc_us);

/// The fractional year of a UTC instant: year + (day of year + time of day) / days in the year.
IMUCAL_EXPORT double year_from_utc_us(std::int64_t utc_us);

/// The fractional year now (the system clock, UTC).
IMUCAL_EXPORT double year_now();  // the middle of today, UTC

/// "2015-11-21T23:44:25Z".
IMUCAL_EXPORT std::string utc_text(std::int64_t utc_us);

}  // namespace imucal
