#pragma once
// heading_against_yaw() on an attitude track built once by the caller (the compass stage asks
// several times over one flight's attitude). Internal.

#include "fit/flight_mag_data.hpp"
#include "imucal/flight_heading.hpp"

namespace imucal::detail {

HeadingStats heading_against_yaw(std::span<const Sample> field_body, const AttitudeTrack& track, double declination_deg, double lag_s,
                                 HeadingSeries* series = nullptr, std::size_t series_points = 2000);

}  // namespace imucal::detail
