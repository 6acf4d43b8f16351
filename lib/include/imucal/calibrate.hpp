#pragma once
/// @file calibrate.hpp
/// The calibration tasks: accelerometer from still poses, magnetometer from a tumble.

#include <span>
#include <vector>

#include "imucal/expected.hpp"
#include "imucal/export.hpp"
#include "imucal/feature_point.hpp"
#include "imucal/registry.hpp"
#include "imucal/sensor_result.hpp"
#include "imucal/static_detector.hpp"
#include "imucal/task_options.hpp"
#include "imucal/types.hpp"

namespace imucal {

/// Accelerometer from feature points (given, or from detect_static()).
IMUCAL_EXPORT Expected<SensorResult> calibrate_accel_points(const Registry& registry,
                                                            std::vector<FeaturePoint> points,
                                                            const AccelTaskOptions& options);
/// The holds of an accelerometer recording (helped by gyro samples if any) and a feature point
/// per hold: what calibrate_accel() fits. An error says why there are none.
struct AccelFeatures {
  StaticDetection detection;
  std::vector<FeaturePoint> points;
};
IMUCAL_EXPORT Expected<AccelFeatures> accel_features(std::span<const Sample> accel, std::span<const Sample> gyro,
                                                     const StaticOptions& options);
/// The fit of accel_features()' points; the result keeps the detection.
IMUCAL_EXPORT Expected<SensorResult> fit_accel_features(const Registry& registry, AccelFeatures features,
                                                        const AccelTaskOptions& options);
/// Accelerometer from a recording: detects holds (helped by gyro samples if any), then fits.
IMUCAL_EXPORT Expected<SensorResult> calibrate_accel(const Registry& registry,
                                                     std::span<const Sample> accel,
                                                     std::span<const Sample> gyro,
                                                     const AccelTaskOptions& options);
/// Magnetometer from every sample of a tumble.
IMUCAL_EXPORT Expected<SensorResult> calibrate_mag(const Registry& registry,
                                                   std::span<const Sample> mag,
                                                   const MagTaskOptions& options);
/// Magnetometer from bare vectors (a .mat matrix with no time base).
IMUCAL_EXPORT Expected<SensorResult> calibrate_mag_vectors(const Registry& registry,
                                                           std::span<const Vec3> mag,
                                                           const MagTaskOptions& options);

}  // namespace imucal
