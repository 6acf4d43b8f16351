#pragma once
/// @file calibrate.hpp
/// The calibration tasks: accelerometer from still poses, magnetometer from a tumble.

#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "imucal/calibration.hpp"
#include "imucal/device_slot.hpp"
#include "imucal/expected.hpp"
#include "imucal/export.hpp"
#include "imucal/feature_point.hpp"
#include "imucal/field_model.hpp"
#include "imucal/quality.hpp"
#include "imucal/firmware_params.hpp"
#include "imucal/registry.hpp"
#include "imucal/rejected_readings.hpp"
#include "imucal/solver.hpp"
#include "imucal/static_detector.hpp"

namespace imucal {

/// Standard gravity, m/s² (the default accelerometer target; the course uses 9.8).
inline constexpr double kStandardGravity_mps2 = 9.80665;

/// Where the initial guess comes from.
enum class InitialGuess {
  kAuto,    ///< course_lm on near-SI data: the course's p_init; otherwise from the data
  kData,    ///< algebraic ellipsoid/sphere fit of the data (copes with raw counts)
  kCourse,  ///< the course's p_init: k = 1, b = 0.1 (accel) or 0.01 (mag)
};

struct AccelTaskOptions {
  std::string model = "diag_k";
  std::string solver = "ceres_lm";
  double gravity_mps2 = kStandardGravity_mps2;  ///< target magnitude (1 = the course's analysis experiment)
  InitialGuess initial = InitialGuess::kAuto;
  SolverOptions solver_options;
  StaticOptions static_options;
  std::optional<FirmwareCalibration> decalibrate;  ///< undo this before fitting
  std::string raw_unit = "m/s^2";
  /// Unit of the gyro samples, "rad/s" or "counts" (sets which readings are impossible).
  std::string gyro_unit = "rad/s";
  std::string target_source;  ///< recorded as target.source; empty: "default" or "user"
  IMUCAL_EXPORT bool is_valid(std::string* why) const;
};

struct MagTaskOptions {
  std::string model = "ellipsoid";
  std::string solver = "ceres_lm";
  /// Field magnitude to fit to, gauss; nullopt: divide by the mean norm and fit to 1 (course).
  std::optional<double> field_gauss;
  InitialGuess initial = InitialGuess::kAuto;
  SolverOptions solver_options;
  std::optional<FirmwareCalibration> decalibrate;
  std::string raw_unit = "gauss";
  std::string target_source;  ///< recorded as target.source; empty: "user" or "normalized"
  IMUCAL_EXPORT bool is_valid(std::string* why) const;
};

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
  std::optional<PlotData> plot;        ///< for the HTML report
  /// The firmware's device id and calibration slot of the sensor (from a log), for exports.
  std::optional<DeviceSlot> device;
  /// One paragraph: model, parameters ± 1σ, residuals before → after.
  IMUCAL_EXPORT std::string brief() const;
};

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

/// Angle between calibrated gravity and calibrated field over still poses (dip consistency).
struct DipReport {
  double mean_deg = 0, spread_deg = 0;  ///< mean and standard deviation over poses
  std::optional<double> expected_deg;   ///< 90 + WMM inclination, when a position is known
  std::size_t poses = 0;
};

/// The parameters a firmware calibration was undone with (`--decal-params`): where they came
/// from and each value read.
struct DecalReport {
  std::string file;                              ///< the parameter file
  int vehicle = -1;                              ///< its vehicle id used; -1: the file names none
  std::string firmware;                          ///< whose formulas: "px4" or "ardupilot"
  std::map<std::string, double> values;          ///< name → value, every parameter read
  std::map<std::string, std::size_t> lines;      ///< name → line in the file
};

/// The dip from a recording: in each still pose of `accel` (its points' spans), the angle
/// between calibrated gravity and the calibrated field averaged over the same span of `mag`
/// (samples as logged; `undo` is the firmware calibration to take off first, may be null).
/// The mean is 90° + the inclination. Nothing with fewer than 3 poses holding 3 samples each.
IMUCAL_EXPORT std::optional<DipReport> measure_dip(const SensorResult& accel, const SensorResult& mag,
                                                   std::span<const Sample> mag_logged, const FirmwareCalibration* undo);

/// Everything imucal-batch produces for one input file.
struct InputResult {
  std::string imucal_version;
  std::string input;    ///< path as given
  std::string format;   ///< reader name
  std::vector<std::string> warnings;
  std::vector<SensorResult> calibrations;
  std::vector<SensorFailure> failures;
  std::optional<GeoPosition> position;  ///< where the field came from, if known
  std::optional<ExpectedField> field;   ///< WMM and normal gravity there
  std::optional<DipReport> dip;
  std::optional<DecalReport> decal_params;  ///< when a parameter file undid a calibration
  std::vector<std::pair<std::string, double>> timings_ms;  ///< where the time went (stage or sensor, ms)
};

/// The expected field as JSON (imucal-batch --field): F_nT, H_nT, X_nT, Y_nT, Z_nT, I_deg,
/// D_deg, g_mps2, model, date.
IMUCAL_EXPORT std::string field_to_json(const ExpectedField& f, const GeoPosition& p, int indent = 2);

/// The JSON document of docs/json-schema.md (keys stable, numbers at full precision).
IMUCAL_EXPORT std::string to_json(const InputResult& result, int indent = 2);
/// A result document back from its JSON (to_json's output, or a Python result dict dumped):
/// per calibration the sensor, model, M, b, units, normalisation, target, parameters ± 1σ and
/// device, which is what the exporters and brief() need. Errors name the key that is wrong.
IMUCAL_EXPORT Expected<InputResult> result_from_json(std::string_view json);
/// Text from an input that is not valid UTF-8 (a warning quoting a damaged file, a log's
/// stream name) is replaced by U+FFFD, and the document's warnings say so. `utf8_replaced`
/// (may be null) is set when that happened, so that the caller can warn too.
IMUCAL_EXPORT std::string to_json(const InputResult& result, int indent, bool* utf8_replaced);
/// The warning added then.
inline constexpr const char* kUtf8ReplacedWarning =
    "some text of the input is not valid UTF-8: it was replaced by U+FFFD in this JSON";

/// A self-contained HTML report of one input (inline SVG, no scripts).
IMUCAL_EXPORT std::string html_report(const InputResult& result);
/// The summary page over several inputs: one row per input and calibrated sensor, and the
/// spread of each parameter across inputs. `links[i]` is the report file of results[i].
IMUCAL_EXPORT std::string html_summary(const std::vector<InputResult>& results, const std::vector<std::string>& links);

/// imucal's version string.
IMUCAL_EXPORT std::string_view version();

}  // namespace imucal
