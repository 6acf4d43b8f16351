#pragma once
// heading_against_yaw() on an attitude track built once by the caller (the compass stage asks
// several times over one flight's attitude). Internal.

#include <functional>

#include "fit/flight_mag_data.hpp"
#include "imucal/flight_heading.hpp"

namespace imucal::detail {

HeadingStats heading_against_yaw(std::span<const Sample> field_body, const AttitudeTrack& track, double declination_deg, double lag_s,
                                 HeadingSeries* series = nullptr, std::size_t series_points = 2000);

/// One field judged by headings_against_yaw(): its reading by sample index, called in index
/// order; `stats` gets the result.
struct HeadingField {
  std::function<Vec3(std::size_t)> value;
  HeadingSeries* series = nullptr;
  HeadingStats stats;
};

/// heading_against_yaw() for several fields read at the same times (`times`: their stream),
/// each time's attitude looked up once.
void headings_against_yaw(std::span<const Sample> times, std::span<HeadingField> fields, const AttitudeTrack& track,
                          double declination_deg, double lag_s, std::size_t series_points = 2000);

}  // namespace imucal::detail
