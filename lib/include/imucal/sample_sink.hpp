#pragma once
/// @file sample_sink.hpp
/// The push interface every reader writes into, and SampleBuffer, the sink that keeps it all.

#include <map>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "imucal/export.hpp"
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
  void on_param(std::string_view name, double value) override { params_[std::string(name)] = value; }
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
  std::vector<std::string> warnings_;
  std::size_t warning_count_ = 0;
  std::string fatal_;
};

/// All samples of one sensor, in time order (a copy of the matching ones).
IMUCAL_EXPORT std::vector<Sample> select(const std::vector<Sample>& samples, SensorId id);

}  // namespace imucal
