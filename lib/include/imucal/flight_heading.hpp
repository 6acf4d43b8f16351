#pragma once
/// @file flight_heading.hpp
/// The heading a compass gives along a flight against the log's own yaw: the calibrated field,
/// tilt-compensated with the log's roll and pitch, turned into a magnetic heading, plus the
/// declination (true heading), minus the log's yaw (ATT.Yaw).

#include <optional>
#include <span>
#include <vector>

#include "imucal/export.hpp"
#include "imucal/flight_samples.hpp"
#include "imucal/types.hpp"

namespace imucal {

/// Mean and RMS of (compass heading − log's yaw), wrapped to ±180°.
struct HeadingStats {
  double mean_deg = 0, rms_deg = 0;
  std::size_t n = 0;
};

/// The heading of a body-frame field at an attitude (its roll and pitch only), true north:
/// atan2(−h_y, h_x) + declination, h the field levelled; degrees in [0, 360).
IMUCAL_EXPORT double tilt_compensated_heading_deg(const Vec3& field_body, const Eigen::Quaterniond& body_to_ned, double declination_deg);

/// The log's yaw of an attitude (ZYX Euler), degrees in [0, 360).
IMUCAL_EXPORT double yaw_deg_of(const Eigen::Quaterniond& body_to_ned);

/// Each field sample's heading error against the attitude at its time minus lag_s (samples
/// outside the attitude's span are skipped; a long flight is evenly thinned to 100000 samples). `t_s`, `error_deg`, `log_yaw_deg`, when not null,
/// get the per-sample series (time from the first field sample).
struct HeadingSeries {
  std::vector<double> t_s, error_deg, heading_deg, log_yaw_deg;
};
IMUCAL_EXPORT HeadingStats heading_against_yaw(std::span<const Sample> field_body, std::span<const AttitudeSample> attitude,
                                               double declination_deg, double lag_s, HeadingSeries* series = nullptr,
                                               std::size_t series_points = 2000);

}  // namespace imucal
