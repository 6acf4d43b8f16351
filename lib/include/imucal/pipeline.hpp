#pragma once
/// @file pipeline.hpp
/// One input file to its result, the way imucal-batch does it, as a short sequence of named
/// stages (Ceres' Solver::Solve shape). calibrate_input() runs them all; each stage is public so
/// that a host (the live Session, a ground station) can run the ones it needs on its own data.
///
///   read → position_and_date → select_streams → decalibrate → thermal → feature_points → fit
///   → dip → judge → plot_data → compasses → result

#include <cstdint>
#include <functional>
#include <map>
#include <span>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "imucal/device_slot.hpp"
#include "imucal/calibrate.hpp"
#include "imucal/dip.hpp"
#include "imucal/input_result.hpp"
#include "imucal/version.hpp"
#include "imucal/field_model.hpp"
#include "imucal/firmware_params.hpp"
#include "imucal/gyro_calibrate.hpp"
#include "imucal/input.hpp"
#include "imucal/registry.hpp"
#include "imucal/sample_sink.hpp"

namespace imucal {

/// (SensorKind, instance): one stream of an input.
using StreamKey = std::pair<int, int>;
inline StreamKey stream_key(SensorId id) { return {static_cast<int>(id.kind), id.instance}; }

/// What to calibrate and with which targets (imucal-batch's options without the output ones).
struct PipelineOptions {
  std::vector<SensorKind> sensors;          ///< empty: every accelerometer and magnetometer found (the gyro only when named)
  AccelTaskOptions accel;
  MagTaskOptions mag;
  GyroTaskOptions gyro;                     ///< when sensors names the gyro (never by default)
  ThermalTaskOptions thermal;               ///< offsets against temperature (auto: a still warm-up)
  /// Magnetometer method: "sphere", "flight" (the WMM vector and the log's attitude), or "auto":
  /// flight when the sphere fit is refused for coverage and the log holds attitude.
  std::string mag_method = "auto";
  ReaderOptions reader;
  std::string format;                       ///< forced reader name; empty: detect
  std::string gyro_file;                    ///< imu_tk: the gyro samples of the same recording
  std::optional<DecalParams> decal_params;  ///< a checked parameter file to undo the calibration with
  int decal_instance = 0;                   ///< its sensor slot
  std::optional<GeoPosition> position;      ///< the WMM target and local gravity; nullopt: the log's GPS
  double position_year = 0;                 ///< the date (--date), over the log's GPS time; 0: the GPS time, else today
  FieldModel field_model = FieldModel::kWmm; ///< the WMM of the date, or WMMHR (--field-model wmmhr)
  bool gravity_given = false;               ///< accel.gravity_mps2 wins over local gravity
  bool field_given = false;                 ///< mag.field_gauss wins over the WMM
  bool keep_samples = true;                 ///< false: only running statistics per stream (listing)
  bool diagnostics = false;                 ///< a failed accelerometer keeps the holds found and refused
  bool plots = false;                       ///< fill SensorResult::plot and SensorFailure::plot
  std::function<void(const std::string&)> status;  ///< hears each stage start ("calibrating mag0")
};

/// Running statistics of one stream (what a listing shows without keeping samples).
struct StreamSummary {
  std::size_t count = 0;
  std::int64_t first_us = 0, last_us = 0;
  Vec3 ref = Vec3::Zero(), sum = Vec3::Zero(), sq = Vec3::Zero();  ///< about the first reading
  /// Inline: a listing adds every sample of the log.
  void add(const Sample& s) {
    if (count == 0) first_us = s.t_us, ref = s.value;
    last_us = s.t_us;
    const Vec3 d = s.value - ref;
    sum += d;
    sq += d.cwiseProduct(d);
    ++count;
  }
  IMUCAL_EXPORT Vec3 mean() const;
  IMUCAL_EXPORT Vec3 sd() const;  ///< sample standard deviation per axis
  double rate_hz() const {
    const double span_s = count > 1 ? static_cast<double>(last_us - first_us) * 1e-6 : 0.0;
    return span_s > 0 ? static_cast<double>(count - 1) / span_s : 0.0;
  }
};

/// Everything one input holds (stage read's output).
struct Recording {
  std::string path;
  std::string format;                                     ///< the reader that read it
  std::map<StreamKey, std::vector<Sample>> streams;       ///< samples per stream (keep_samples)
  std::map<StreamKey, StreamSummary> summaries;           ///< per stream when samples are not kept
  std::map<StreamKey, StreamInfo> info;                   ///< what each stream is, where the reader said
  std::vector<StreamInfo> stream_list;                    ///< the same, in the reader's order
  std::vector<GivenFeature> features;                     ///< poses the source averaged already
  std::vector<GeoFix> fixes;
  std::map<StreamKey, std::vector<TemperatureReading>> temperatures;  ///< per accel/gyro stream, time order (keep_samples)
  std::map<int, std::vector<BaroReading>> baros;          ///< per barometer instance (keep_samples)
  std::vector<AttitudeSample> attitude;                   ///< the vehicle's attitude, time order (keep_samples)
  std::string attitude_source;                            ///< the message it came from (the log's best estimate)
  std::vector<CurrentSample> current;                     ///< battery current, time order (keep_samples)
  std::vector<ThrottleSample> throttle;                   ///< motor throttle 0..1, time order (keep_samples)
  std::map<std::string, std::size_t> flight_inputs;       ///< messages read per flight input ("attitude ATT", "battery current", "throttle")
  ParamSet params;                                        ///< the log's parameters
  std::map<std::string, std::string> log_info;            ///< firmware, version, board, ...
  std::size_t sample_count = 0;
  std::string firmware() const {
    auto it = log_info.find("firmware");
    return it == log_info.end() ? std::string() : it->second;
  }
  /// firmware() as the enum; std::nullopt when the log does not say (a CSV) or says another.
  std::optional<Firmware> firmware_kind() const { return firmware_from_string(firmware()); }
  /// The temperature readings of a sensor's chip: its own, else those of the other inertial
  /// sensor of the same instance (accelerometer and gyro share a chip); empty if none.
  IMUCAL_EXPORT const std::vector<TemperatureReading>& temperature(SensorId id) const;
  const std::vector<Sample>& stream(SensorId id) const {
    static const std::vector<Sample> kNone;
    auto it = streams.find(stream_key(id));
    return it == streams.end() ? kNone : it->second;
  }
};

/// One sensor on its way through the stages.
struct SensorPlan {
  SensorId id;
  std::optional<FirmwareCalibration> decal = std::nullopt;  ///< the firmware calibration undone first (stage decalibrate)
  bool given_points = false;                 ///< the source averaged the poses (PSP, AccRaw.mat)
  std::vector<FeaturePoint> points = {};     ///< accelerometer feature points (stage feature_points)
  std::optional<StaticDetection> detection = std::nullopt;  ///< the holds they came from
  bool failed = false;                       ///< a stage could not go on with it
  bool reported = true;                      ///< false: fitted only for another sensor (the gyro needs the accelerometer's)
  std::string failure = {};                  ///< why it failed, when not reported
  std::optional<Affine> fitted = std::nullopt;  ///< its fit, when not reported
};

/// The state the stages pass along: options (targets filled in by position_and_date), the
/// recording, one plan per sensor, and the result being built.
struct PipelineRun {
  const Registry* registry = nullptr;
  PipelineOptions options;
  Recording recording;
  std::vector<SensorPlan> plans;
  std::map<StreamKey, RejectedReadings> impossible;  ///< readings removed per stream (select_streams)
  InputResult result;
  std::vector<std::pair<std::string, double>> timings_ms;  ///< stage or sensor → wall time
  IMUCAL_EXPORT bool wanted(SensorKind k) const;  ///< asked for by options.sensors
  /// Marks a plan failed: a SensorFailure in the result, or its message kept when not reported.
  IMUCAL_EXPORT void fail(SensorPlan& plan, SensorFailure failure);
  /// The firmware calibration undone for a sensor's data (null: none).
  IMUCAL_EXPORT const FirmwareCalibration* decal_of(SensorId id) const;
};

/// The stages, in order. Each reads what the ones before it left in the run; a sensor that
/// cannot go on gets a SensorFailure in run.result and is skipped by the later stages.
namespace stages {
/// Reads the input (and options.gyro_file). Fails only when nothing could be read.
IMUCAL_EXPORT Expected<void> read(PipelineRun& run, const std::string& path);
/// Where and when: options.position or the median GPS fix; the date from --date, else the
/// GPS fixes' UTC time, else today; the field of the date's WMM epoch and local gravity there
/// become the targets unless given.
IMUCAL_EXPORT Expected<void> position_and_date(PipelineRun& run);
/// Which streams are calibrated: raw units detected, impossible readings removed, thin streams
/// refused with a reason, calibrated streams only where no raw one exists.
IMUCAL_EXPORT void select_streams(PipelineRun& run);
/// The firmware calibration to undo per sensor: --decal-params, else the log's own parameters.
/// A temperature correction the firmware applied before logging (ArduPilot's INS_TCALn) is
/// added back to the samples first (undo_thermal_correction).
IMUCAL_EXPORT void decalibrate(PipelineRun& run);
/// ArduPilot logs IMU readings after its INS_TCALn correction: adds it back, with the logged
/// IMU temperature, in the frame the firmware applied it (part of decalibrate).
IMUCAL_EXPORT void undo_thermal_correction(PipelineRun& run);
/// Thermal offsets of every accelerometer, gyro and barometer with a temperature, from the
/// still parts (options.thermal: auto when the input is a still warm-up, which then is not
/// sphere-fitted unless options.sensors names the sensors).
IMUCAL_EXPORT void thermal(PipelineRun& run);
/// Accelerometer holds and their feature points (or the source's given points).
IMUCAL_EXPORT void feature_points(PipelineRun& run);
/// The fits: accelerometer from its points, magnetometer from every sample.
IMUCAL_EXPORT void fit(PipelineRun& run);
/// Coverage, firmware checks, uncertainty in degrees and advice for each calibration.
IMUCAL_EXPORT void judge(PipelineRun& run);
/// The dip between the first calibrated accelerometer and magnetometer.
IMUCAL_EXPORT void dip(PipelineRun& run);
/// The report's figures (options.plots).
IMUCAL_EXPORT void plot_data(PipelineRun& run);
/// Every magnetometer's heading against the log's yaw, and the compasses checked against each
/// other and the WMM vector (consistency, trust, priority, rotation); after plot_data, whose
/// figures it extends with the flight's.
IMUCAL_EXPORT void compasses(PipelineRun& run);
/// Device ids and slots from the log, and the result.
IMUCAL_EXPORT InputResult result(PipelineRun& run);
}  // namespace stages

/// Options by name, for hosts that are not C++ (the C API, Python): a JSON object with any of
/// sensors (["accel", "mag"]), format, accel_model, mag_model, lat_deg and lon_deg (together),
/// alt_m, date ("2025-06-01" or a decimal year), field_model ("wmm" or "wmmhr"), gravity_mps2,
/// field_gauss, thermal ("auto", "on", "off"), method ("auto", "sphere", "flight": the
/// magnetometer's). Errors name the key.
IMUCAL_EXPORT Expected<PipelineOptions> pipeline_options_from_json(std::string_view json);

/// The calibration slot whose parameters the firmware applied to a calibrated stream.
IMUCAL_EXPORT int log_slot(const Recording& recording, const StreamInfo& stream);

/// A sensor's firmware slot and device id from the log (nothing when the firmware or the
/// stream is unknown); `source` names how it was found, after the stream's name.
IMUCAL_EXPORT std::optional<DeviceSlot> stream_device(const Recording& recording, SensorId id);

/// Every stage on one input: what imucal-batch prints and writes, as a result.
IMUCAL_EXPORT Expected<InputResult> calibrate_input(const Registry& registry, const std::string& path,
                                                    const PipelineOptions& options);

/// Several logs of one vehicle into one result (imucal-batch --combine): each compass matched
/// across the logs (device id, else instance; an error names the file that differs), its flight
/// data of every log (each with its own WMM vector, attitude, lag and calibration undone)
/// pooled into one flight fit. Magnetometers and the flight method only (accel, gyro, --method
/// sphere and --decal-params are refused). The heading, compass check and plots are the first
/// log's; InputResult::combined_inputs and FlightReport::inputs name every log.
IMUCAL_EXPORT Expected<InputResult> calibrate_combined(const Registry& registry, const std::vector<std::string>& paths,
                                                       const PipelineOptions& options);

/// One fit a host made from its own data (vectors, feature points), judged and returned as a
/// result document by the judge and result stages. `raw_mag`: a magnetometer's raw readings the
/// fit used (the judge's coverage and residuals); an accelerometer's points are in the fit.
IMUCAL_EXPORT InputResult judged_result(const Registry& registry, SensorResult fit, std::span<const Vec3> raw_mag,
                                        const std::string& input, const std::string& format);

/// "accel0", "mag1".
IMUCAL_EXPORT std::string sensor_name(SensorId id);

}  // namespace imucal
