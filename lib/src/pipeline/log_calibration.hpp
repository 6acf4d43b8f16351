#pragma once
// The calibration a log's firmware applied to a magnetometer, in the flight fit's terms
// (calibrated = M·(raw + b) + k·u): where the flight's undetermined terms are held, and what the
// field looked like in flight.

#include <optional>
#include <string>

#include "imucal/pipeline.hpp"

namespace imucal::detail {

struct LogMagCalibration {
  /// M, b (gauss) on the stream's decalibrated readings; the result is in the body frame (M
  /// holds the firmware's rotation, see raw_frame).
  Affine affine;
  Vec3 per_unit = Vec3::Zero();  ///< k, gauss per unit of `source`
  std::string source;         ///< "current", "throttle" or "" (no compensation applied)
};

/// The stream's own decalibration (a calibrated stream); ArduPilot's COMPASS_OFS*, DIA*, ODI*,
/// SCALE* and MOT* for a MAG stream whose raw the reader recovered; PX4's CAL_MAGn_* of the slot
/// of a raw sensor_mag; nothing when the log has none of these.
std::optional<LogMagCalibration> log_mag_calibration(const PipelineRun& run, SensorId id);

/// How the firmware turns the magnetometer's (decalibrated) readings into the body frame: the
/// rotation in its calibration (the polar factor of the undone M), or for PX4's raw sensor_mag
/// the slot's CAL_MAGn_ROT / SENS_BOARD_ROT and board offsets; identity for readings already in
/// the body frame. An error when the calibration mirrors the axes (no rotation does).
Expected<SensorFrame> raw_frame(const PipelineRun& run, SensorId id);

/// PX4 before 1.12 applied CAL_MAGn_* to sensor_mag in the driver: a calibration from it is the
/// remainder on top of the vehicle's (the note to give), nothing for other streams and logs.
std::optional<std::string> px4_precalibrated_note(const Recording& rec, SensorId id);

}  // namespace imucal::detail
