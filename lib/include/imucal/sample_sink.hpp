#pragma once
/// @file sample_sink.hpp
/// The push interface every reader writes into, and SampleBuffer, the sink that keeps it all.

#include <map>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "imucal/export.hpp"
#include "imucal/flight_samples.hpp"
#include "imucal/thermal.hpp"
#include "imucal/types.hpp"

namespace imucal {

/// A feature point that the source already averaged (the course's PSP channels 4–6, the rows
/// of `AccRaw.mat`): one reading per pose, with no samples behind it.
struct GivenFeature {
  SensorId id;                 ///< sensor it belongs to
  Vec3 mean = Vec3::Zero();    ///< averaged reading, sensor frame, sensor units
  std::int64_t t_us = 0;       ///< when the source wrote it (0 if unknown)
  std::int64_t position = 0;   ///< record or column index in the source (for messages)
};

/// A stream of one sensor in a log: where it came from and whether the firmware had already
/// calibrated it.
struct StreamInfo {
  SensorId id;                    ///< the SensorId its samples carry
  std::string source;             ///< topic or message name as in the log: sensor_accel, IMU, RAW_IMU
  int source_instance = 0;        ///< multi_id / I column / IMU2 → 1
  std::uint32_t device_id = 0;    ///< ULog device_id (0 if unknown)
  bool calibrated = false;        ///< the firmware applied its calibration before logging
};

/// A position fix (GPS in a log or stream).
struct GeoFix {
  std::int64_t t_us = 0;
  double lat_deg = 0, lon_deg = 0, alt_m = 0;  ///< alt above MSL or ellipsoid as the source gives
  int fix_type = 0;                            ///< 0/1 none, 2 2D, 3 3D, ...
  std::string source;                          ///< message or topic name
  std::int64_t utc_us = 0;                     ///< the receiver's UTC time of the fix, µs since 1970 (0: not given)
};

/// Receives what a reader decodes. Every method defaults to doing nothing, so a consumer
/// overrides only what it needs (ulog_cpp's DataHandlerInterface shape).
class IMUCAL_EXPORT SampleSink {
 public:
  virtual ~SampleSink();
  /// The format the reader recognised, e.g. "csv", "psp-v01" (called once, before data).
  virtual void on_format(std::string_view format) { (void)format; }
  /// One decoded sample, in the units of SensorKind (or raw counts where the source has them).
  virtual void on_sample(const Sample& sample) { (void)sample; }
  /// A reader's estimate of how many readings per sensor are coming (so a sink can reserve).
  virtual void on_size_hint(std::size_t readings_per_sensor) { (void)readings_per_sensor; }
  /// Many samples at once, in source order (readers that decode in bulk); defaults to
  /// on_sample() for each.
  virtual void on_samples(std::span<const Sample> samples) {
    for (const Sample& s : samples) on_sample(s);
  }
  /// One averaged feature point given by the source.
  virtual void on_feature(const GivenFeature& feature) { (void)feature; }
  /// A sensor stream, announced before its first sample.
  virtual void on_stream(const StreamInfo& info) { (void)info; }
  /// A position fix.
  virtual void on_fix(const GeoFix& fix) { (void)fix; }
  /// A sensor chip's temperature (readers send it as the log has it, per message).
  virtual void on_temperature(const TemperatureReading& reading) { (void)reading; }
  /// A barometer reading (pressure and its chip's temperature).
  virtual void on_baro(const BaroReading& reading) { (void)reading; }
  /// The vehicle's attitude (ArduPilot XKQ/NKQ/XKF1/NKF1/EKF1/ATT/AHR2, PX4 vehicle_attitude),
  /// in time order per source (AttitudeSample::source).
  virtual void on_attitude(const AttitudeSample& attitude) { (void)attitude; }
  /// The battery current (ArduPilot BAT/CURR, PX4 battery_status), amperes.
  virtual void on_current(const CurrentSample& current) { (void)current; }
  /// The motors' throttle, 0..1 (ArduPilot CTUN, PX4 actuator_motors).
  virtual void on_throttle(const ThrottleSample& throttle) { (void)throttle; }
  /// Metadata: "firmware" (px4, ardupilot), "version", "board", "sys_name", ...
  virtual void on_info(std::string_view key, std::string_view value) { (void)key, (void)value; }
  /// A parameter found in the source (firmware parameter or metadata).
  virtual void on_param(std::string_view name, double value) { (void)name, (void)value; }
  /// A problem in the bytes. `recoverable`: the reader skipped the bad part and goes on;
  /// otherwise nothing after this point can be decoded. The message names the position.
  virtual void on_error(std::string_view message, bool recoverable) { (void)message, (void)recoverable; }
};

/// Collects everything a reader pushes (the simple case beside streaming).
class IMUCAL_EXPORT SampleBuffer : public SampleSink {
 public:
  void on_format(std::string_view format) override { format_ = std::string(format); }
  void on_sample(const Sample& sample) override { samples_.push_back(sample); }
  void on_samples(std::span<const Sample> s) override { samples_.insert(samples_.end(), s.begin(), s.end()); }
  void on_feature(const GivenFeature& feature) override { features_.push_back(feature); }
  void on_param(std::string_view name, double value) override {
    // The first value (the log's start) is what calibrated the data that follow; later
    // changes are kept as well, by count.
    if (params_.emplace(std::string(name), value).second == false && params_[std::string(name)] != value) ++param_changes_;
  }
  void on_stream(const StreamInfo& info) override { streams_.push_back(info); }
  void on_fix(const GeoFix& fix) override { fixes_.push_back(fix); }
  void on_info(std::string_view key, std::string_view value) override { info_[std::string(key)] = std::string(value); }
  const std::vector<StreamInfo>& streams() const { return streams_; }
  const std::vector<GeoFix>& fixes() const { return fixes_; }
  const std::map<std::string, std::string>& info() const { return info_; }
  std::size_t param_changes() const { return param_changes_; }
  void on_error(std::string_view message, bool recoverable) override;

  const std::string& format() const { return format_; }
  std::vector<Sample>& samples() { return samples_; }
  const std::vector<Sample>& samples() const { return samples_; }
  const std::vector<GivenFeature>& features() const { return features_; }
  const std::map<std::string, double>& params() const { return params_; }
  /// Recoverable problems, in order (rows dropped and why).
  const std::vector<std::string>& warnings() const { return warnings_; }
  /// The first unrecoverable error, empty if none.
  const std::string& fatal() const { return fatal_; }
  /// Number of recoverable problems reported (warnings() keeps at most the first 100).
  std::size_t warning_count() const { return warning_count_; }

 private:
  std::string format_;
  std::vector<Sample> samples_;
  std::vector<GivenFeature> features_;
  std::map<std::string, double> params_;
  std::vector<StreamInfo> streams_;
  std::vector<GeoFix> fixes_;
  std::map<std::string, std::string> info_;
  std::size_t param_changes_ = 0;
  std::vector<std::string> warnings_;
  std::size_t warning_count_ = 0;
  std::string fatal_;
};

/// All samples of one sensor, in time order (a copy of the matching ones).
IMUCAL_EXPORT std::vector<Sample> select(const std::vector<Sample>& samples, SensorId id);

}  // namespace imucal
