#pragma once
/// @file feature_point.hpp
/// Feature points: one averaged reading per still pose.

#include <span>
#include <string>
#include <vector>

#include "imucal/export.hpp"
#include "imucal/sample_sink.hpp"
#include "imucal/static_detector.hpp"
#include "imucal/types.hpp"

namespace imucal {

/// One averaged still reading.
struct FeaturePoint {
  Vec3 mean = Vec3::Zero();      ///< mean reading, sensor frame, sensor units
  /// Covariance of the mean (sample covariance / count), (sensor unit)²; zero when the
  /// source gave the point without its samples (then the fit estimates the noise).
  Mat3 cov = Mat3::Zero();
  std::size_t count = 0;          ///< samples averaged (0 for a given point)
  std::int64_t t_begin_us = 0;    ///< first sample, µs
  std::int64_t t_end_us = 0;      ///< last sample, µs
  std::string label = "other";    ///< nearest course pose (after calibration)
  bool has_cov() const { return count > 1; }
};

/// Averages each still interval of `samples` into a feature point.
IMUCAL_EXPORT std::vector<FeaturePoint> make_feature_points(std::span<const Sample> samples,
                                                            std::span<const StaticInterval> intervals);

/// Turns given (pre-averaged) feature points into FeaturePoints without covariance.
IMUCAL_EXPORT std::vector<FeaturePoint> from_given(std::span<const GivenFeature> given);

}  // namespace imucal
