// Stage read: the input's streams, parameters, fixes and metadata into run.recording.

#include <filesystem>
#include <tuple>
#include <fmt/format.h>

#include "imucal/pipeline.hpp"
#include "pipeline/recording_sink.hpp"

namespace imucal::stages {

namespace {

// A reader option given for an input of another format would be ignored silently.
std::string option_for_other_format(const ReaderOptions& o, const std::string& format) {
  auto not_for = [&](const std::string& opt, const char* want, const char* what) {
    return format == want ? std::string() : fmt::format("{} applies to {}; this input is {} (drop the option)", opt, what, format);
  };
  if (!o.mat_variable.empty()) return not_for("--var " + o.mat_variable, "mat", "MATLAB .mat files");
  if (!o.channels.empty()) return not_for("--channels", "psp", "PSP binary-logger files");
  if (o.mavlink_sysid >= 0 || o.mavlink_compid >= 0) return not_for("--sysid/--compid", "tlog", "MAVLink tlogs");
  return {};
}

// A reader's warning about a sensor the options left out ("MAG is logged corrected ...",
// "mag1 (sensor_mag): ..."), which would only distract.
bool about_unwanted_sensor(const std::string& w, const PipelineRun& run) {
  auto starts = [&](std::initializer_list<const char*> ps) {
    for (const char* p : ps)
      if (w.rfind(p, 0) == 0) return true;
    return false;
  };
  if (!run.wanted(SensorKind::kMag) && starts({"MAG", "mag", "sensor_mag", "vehicle_magnetometer", "COMPASS"})) return true;
  if (!run.wanted(SensorKind::kAccel) && starts({"accel", "sensor_accel", "ACC", "INS_ACC"})) return true;
  return false;
}

// Decode only what is asked for (the gyro helps hold detection, so it comes with accel).
ReaderOptions reader_options(const PipelineOptions& o) {
  ReaderOptions ro = o.reader;
  if (!ro.sensor && o.sensors.size() == 1 && o.sensors[0] != SensorKind::kGyro) ro.sensor = o.sensors[0];
  if (!o.sensors.empty()) {
    ro.sensors = 0;
    for (SensorKind k : o.sensors) {
      ro.sensors |= 1u << static_cast<unsigned>(k);
      if (k == SensorKind::kAccel) ro.sensors |= 1u << static_cast<unsigned>(SensorKind::kGyro);
      if (k == SensorKind::kGyro) ro.sensors |= 1u << static_cast<unsigned>(SensorKind::kAccel);  // its holds
    }
  }
  return ro;
}

// imu_tk keeps the gyro in a file of its own: its samples join the recording as gyro0.
Expected<void> read_gyro_file(PipelineRun& run) {
  const PipelineOptions& o = run.options;
  SampleBuffer gb;
  ReaderOptions go = o.reader;
  go.sensor = SensorKind::kGyro;
  auto g = read_file(*run.registry, o.gyro_file, gb, go, {});
  if (!g) return g.error();
  if (!gb.fatal().empty()) return make_error(ErrorCode::kFormat, o.gyro_file + ": " + gb.fatal());
  std::vector<Sample> gyro;
  for (const Sample& s : gb.samples())
    if (s.id.kind == SensorKind::kGyro) gyro.push_back(s);
  if (!gyro.empty()) run.recording.streams[stream_key(SensorId{SensorKind::kGyro, 0})] = std::move(gyro);
  return {};
}

void keep_metadata(detail::RecordingSink& sink, Recording* rec) {
  rec->streams = std::move(sink.streams());
  rec->summaries = std::move(sink.summaries());
  rec->stream_list = sink.SampleBuffer::streams();
  for (const StreamInfo& si : rec->stream_list) rec->info[stream_key(si.id)] = si;
  rec->features = sink.features();
  rec->fixes = sink.fixes();
  rec->temperatures = std::move(sink.temperatures());
  rec->baros = std::move(sink.baros());
  std::tie(rec->attitude, rec->attitude_source) = sink.take_attitude();
  rec->current = std::move(sink.current());
  rec->throttle = std::move(sink.throttle());
  rec->flight_inputs = sink.flight_inputs();
  rec->params = sink.params();
  rec->log_info = sink.info();
  rec->sample_count = sink.count();
}

}  // namespace

Expected<void> read(PipelineRun& run, const std::string& path) {
  const PipelineOptions& o = run.options;
  InputResult& r = run.result;
  r.imucal_version = std::string(version());
  r.input = path;
  run.recording.path = path;
  if (o.status) {
    std::error_code ec;
    const auto size = std::filesystem::file_size(path, ec);
    o.status(ec ? std::string("reading") : fmt::format("reading {:.1f} MB", static_cast<double>(size) / 1e6));
  }
  detail::RecordingSink sink(o.keep_samples);
  auto format = read_file(*run.registry, path, sink, reader_options(o), o.format);
  if (!format) return format.error();
  r.format = run.recording.format = *format;
  if (std::string why = option_for_other_format(o.reader, r.format); !why.empty())
    return make_error(ErrorCode::kInvalidArgument, path + ": " + why);
  for (const auto& w : sink.warnings())
    if (!about_unwanted_sensor(w, run)) r.warnings.push_back(w);
  if (sink.warning_count() > sink.warnings().size())
    r.warnings.push_back(fmt::format("... and {} more problems of the same kinds", sink.warning_count() - sink.warnings().size()));
  if (!sink.fatal().empty()) {
    // Data before the damage is still used, but say where it stopped.
    if (sink.count() == 0 && sink.features().empty()) return make_error(ErrorCode::kFormat, path + ": " + sink.fatal());
    r.warnings.push_back("stopped reading: " + sink.fatal());
  }
  keep_metadata(sink, &run.recording);
  if (!o.gyro_file.empty()) return read_gyro_file(run);
  return {};
}

}  // namespace imucal::stages
