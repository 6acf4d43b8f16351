#pragma once
/// @file sensor_result.hpp
/// One sensor's calibration and what judges it, or why it failed.

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "imucal/calibration.hpp"
#include "imucal/device_slot.hpp"
#include "imucal/expected.hpp"
#include "imucal/export.hpp"
#include "imucal/feature_point.hpp"
#include "imucal/flight_heading.hpp"
#include "imucal/gyro_report.hpp"
#include "imucal/quality.hpp"
#include "imucal/rejected_readings.hpp"
#include "imucal/solver.hpp"
#include "imucal/static_detector.hpp"

namespace imucal {

/// RMS and largest |residual| of |calibrated| − target.
struct Residuals {
  double rms = 0;
  double max = 0;
  std::size_t n = 0;
};

/// What the calibration was fitted to.
struct Target {
  double value = 0;
  std::string unit;    ///< "m/s^2", "gauss", "normalized"
  std::string source;  ///< "default", "user", "normalized"
  double mean_norm = 0;  ///< normalized targets: the raw mean norm divided out (raw units)
};

/// One feature point as the report shows it.
struct PointReport {
  FeaturePoint point;                ///< raw (decalibrated) mean, covariance, span
  Vec3 calibrated = Vec3::Zero();    ///< after the new calibration
  double residual_before = 0;        ///< |raw| − target (raw data, no calibration)
  double residual_after = 0;         ///< |calibrated| − target
  double residual_autopilot = 0;     ///< |logged| − target, where the data was decalibrated
  double pitch_deg = 0, roll_deg = 0;  ///< from the calibrated reading
  double weight = 1;                 ///< robust weight at the solution
};

/// What the report's figures draw (subsampled; filled by the batch tool when a report is asked).
struct PlotData {
  std::int64_t t0_us = 0;                           ///< the time t_s counts from (the stream's first), µs
  std::vector<double> t_s;                          ///< time of each plotted raw sample, s
  std::vector<Vec3> raw;                            ///< raw (decalibrated) readings
  std::vector<std::pair<double, double>> still_s;   ///< detected holds, s
  std::vector<std::pair<double, double>> rejected_s;  ///< runs refused as holds, s (same order as detection.rejected)
  std::vector<double> res_t_s, res_before, res_after, res_autopilot;  ///< mag: |c| − target per sample
  std::vector<double> pitch_g1_deg, roll_g1_deg;    ///< accel: the same points fitted with g = 1
  std::vector<Vec3> directions;                     ///< mag: calibrated unit directions (subsampled); a failed
                                                    ///< sensor's: raw directions about the centroid (mag) or raw (accel)
  /// Flight (a log with attitude and the WMM vector): |field − WMM in the body frame| per sample,
  /// as logged (the log's calibration) and with the new one, gauss.
  std::vector<double> flight_t_s, flight_res_before, flight_res_after;
  /// The heading from the field (tilt-compensated, true north) as logged and calibrated, and the
  /// log's yaw, degrees.
  std::vector<double> heading_t_s, heading_before_deg, heading_after_deg, heading_log_deg;
  /// Interference: battery current (A) and the field error along the fitted interference
  /// direction without the interference term (gauss), per sample.
  std::vector<double> interference_current_a, interference_error_gauss;
};

/// The compass's heading against the log's yaw, with the log's own calibration and with the new one.
struct HeadingReport {
  HeadingStats before, after;
  double declination_deg = 0;
  std::string before_source;  ///< "log" (the field as logged, the log's calibration) or "raw" (the log applied none)
};

/// One log of a combined flight fit (--combine): what it brought, and what it determined alone.
struct FlightLogPart {
  std::string input;                     ///< the log's path as given
  std::uint32_t device_id = 0;           ///< the compass's device id in that log (0: none logged)
  int instance = 0;                      ///< its instance (stream) in that log
  std::string attitude_source;           ///< the log's attitude message
  std::string field_model;               ///< the WMM epoch of its place and date
  Vec3 field_ned_gauss = Vec3::Zero();   ///< the field vector there
  double lag_s = 0;                      ///< its own lag (its fit alone)
  std::size_t samples_used = 0;          ///< its samples in its fit alone
  std::vector<std::string> determined_alone;  ///< what it determined alone
  std::vector<double> sigma_alone;       ///< 1σ alone, in the combined fit's parameter order (0: held)
};

/// What a flight (vector) calibration of the compass found beside its calibration.
struct FlightReport {
  std::string interference_source;        ///< "current" (battery current), "throttle" (0..1), empty: none fitted
  Vec3 per_unit = Vec3::Zero();           ///< interference, gauss per ampere or per unit throttle (added after M)
  std::string attitude_source;            ///< the log message of the attitude used ("XKQ", "ATT", "vehicle_attitude", ...)
  double lag_s = 0;                       ///< magnetometer time minus attitude time
  std::vector<std::string> determined;    ///< parameters the flight determined
  std::vector<std::string> undetermined;  ///< held at the log's own calibration
  double rms_before_gauss = 0, rms_after_gauss = 0;  ///< |reading − WMM in body|, raw and calibrated
  std::size_t dropped_fast = 0;           ///< samples dropped for fast rotation
  std::vector<FlightLogPart> inputs;      ///< --combine: every log pooled into this fit (empty: one log)
};

/// One sensor's calibration and everything needed to judge it.
struct SensorResult {
  Calibration calibration;
  SolveSummary summary;
  Target target;
  Residuals before, after;
  std::optional<Residuals> autopilot;  ///< with the autopilot's calibration (decalibrated data)
  std::vector<PointReport> points;     ///< accelerometer feature points (empty for mag)
  int distinct_orientations = 0;
  std::vector<std::string> poses_covered;  ///< course poses seen (accel)
  std::optional<StaticDetection> detection;
  std::size_t samples_used = 0;
  /// Impossible readings removed before detection and fit (accel: its stream and the gyro's).
  std::vector<RejectedReadings> rejected;
  std::vector<std::string> warnings;
  std::optional<Quality> quality;      ///< coverage, checks, uncertainty in degrees, advice
  std::optional<GyroReport> gyro;      ///< gyroscope: each rotation between holds, what they determine
  std::optional<PlotData> plot;        ///< for the HTML report
  /// The firmware's device id and calibration slot of the sensor (from a log), for exports.
  std::optional<DeviceSlot> device;
  std::string method = "sphere";       ///< "sphere" (magnitude fit) or "flight" (vector fit, mag)
  std::string method_reason;           ///< why this method: forced, or what auto saw
  std::optional<FlightReport> flight;  ///< the flight fit's figures (method "flight")
  std::optional<HeadingReport> heading;  ///< mag in a log with attitude and a position: heading against the log's yaw
  /// One paragraph: model, parameters ± 1σ, residuals before → after.
  IMUCAL_EXPORT std::string brief() const;
};

/// A sensor that could not be calibrated, and why.
struct SensorFailure {
  SensorId sensor;
  Error error;
  /// Accelerometer from a recording: the holds found and refused, to see why it failed
  /// (filled by imucal-batch for -v and --report).
  std::optional<StaticDetection> detection = std::nullopt;
  /// The raw stream, holds and directions for the report's diagnostic page (--report).
  std::optional<PlotData> plot = std::nullopt;
};

}  // namespace imucal
