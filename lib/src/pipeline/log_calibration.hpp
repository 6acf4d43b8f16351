#pragma once
// The calibration a log's firmware applied to a magnetometer, in the flight fit's terms
// (calibrated = M·(raw + b) + k·u): where the flight's undetermined terms are held, and what the
// field looked like in flight.

#include <optional>
#include <string>

#include "imucal/pipeline.hpp"

namespace imucal::detail {

struct LogMagCalibration {
  Affine affine;              ///< M, b (gauss) on the stream's decalibrated readings
  Vec3 per_unit = Vec3::Zero();  ///< k, gauss per unit of `source`
  std::string source;         ///< "current", "throttle" or "" (no compensation applied)
};

/// The stream's own decalibration (a calibrated stream), or ArduPilot's COMPASS_OFS*, DIA*, ODI*,
/// SCALE* and MOT* for a MAG stream whose raw the reader recovered; nothing when the log has
/// neither.
std::optional<LogMagCalibration> log_mag_calibration(const PipelineRun& run, SensorId id);

}  // namespace imucal::detail
