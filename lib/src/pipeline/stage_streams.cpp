// Stage stream selection: the units of each stream, impossible readings out, and one plan per
// sensor to calibrate. Streams too thin to calibrate get a one-line reason; a stream the firmware
// calibrated is used only when no raw stream of its kind exists.

#include <algorithm>
#include <fmt/format.h>

#include "detail/robust_stats.hpp"
#include "imucal/pipeline.hpp"

namespace imucal::stages {

namespace {

constexpr std::size_t kMinSamples = 100;

// Raw counts (imu_tk) are not m/s^2 or gauss: say so, so that no firmware check or export
// pretends they are.
void detect_units(PipelineRun& run) {
  auto median_norm = [](const std::vector<Sample>& v) {
    std::vector<double> n;
    for (std::size_t i = 0; i < v.size(); i += detail::subsample_stride(v.size(), 1000)) n.push_back(v[i].value.norm());
    return n.empty() ? 0.0 : detail::median_inplace(n);
  };
  for (const auto& [k, v] : run.recording.streams) {
    const auto kind = static_cast<SensorKind>(k.first);
    const std::string counts(to_string(Unit::kCounts));
    if (kind == SensorKind::kAccel && median_norm(v) > 50) run.options.accel.raw_unit = counts;
    if (kind == SensorKind::kGyro && median_norm(v) > 100) run.options.accel.gyro_unit = counts;
    if (kind == SensorKind::kMag && median_norm(v) > 20) run.options.mag.raw_unit = counts;
  }
}

// Impossible readings (a 1e308 between two holds) leave every stream before detection, so that
// the quality checks, plots and dip never see them; each stream's removal is warned about.
void reject_impossible(PipelineRun& run) {
  for (auto& [k, v] : run.recording.streams) {
    const auto kind = static_cast<SensorKind>(k.first);
    const std::string& unit = kind == SensorKind::kAccel  ? run.options.accel.raw_unit
                              : kind == SensorKind::kGyro ? run.options.accel.gyro_unit
                                                          : run.options.mag.raw_unit;
    RejectedReadings rr = reject_impossible_readings(&v, kind, unit);
    if (rr.count == 0) continue;
    if (run.wanted(kind == SensorKind::kGyro ? SensorKind::kAccel : kind))
      run.result.warnings.push_back(sensor_name(SensorId{kind, k.second}) + ": " + rr.message());
    run.impossible[k] = std::move(rr);
  }
}

bool has_raw_stream(const Recording& rec, SensorKind kind) {
  for (const auto& [key, si] : rec.info) {
    if (key.first != static_cast<int>(kind) || si.calibrated) continue;
    auto it = rec.streams.find(key);
    if (it != rec.streams.end() && it->second.size() >= kMinSamples) return true;
  }
  return false;
}

// What to do to record the stream properly, by format.
std::string thin_stream_hint(const std::string& format, const StreamInfo& si) {
  if (format == "ulog") return "log " + si.source + " at full rate, see SDLOG_PROFILE";
  if (format == "dataflash") return "enable raw IMU logging (INS_LOG_BAT_*, LOG_BITMASK)";
  if (format == "tlog") return "stream the message faster (SET_MESSAGE_INTERVAL / SRn_RAW_SENS)";
  return "record longer";
}

std::string stream_label(SensorId id, const StreamInfo& si) {
  return sensor_name(id) + " (" + si.source + (si.source_instance ? " #" + std::to_string(si.source_instance) : "") + ")";
}

// False when the stream is not calibrated (a failure recorded if the options asked for it).
bool usable(PipelineRun& run, SensorId id, const std::vector<Sample>& v) {
  auto it = run.recording.info.find(stream_key(id));
  if (it == run.recording.info.end()) return true;
  const StreamInfo& si = it->second;
  if (v.size() < kMinSamples) {
    if (!run.wanted(id.kind)) return false;
    const double span = v.size() > 1 ? static_cast<double>(v.back().t_us - v.front().t_us) * 1e-6 : 0;
    run.result.failures.push_back(
        {id, Error{ErrorCode::kInsufficientData,
                   fmt::format("{}: {} samples at {:.3g} Hz, too few to calibrate: {}", stream_label(id, si), v.size(),
                               span > 0 ? static_cast<double>(v.size() - 1) / span : 0.0, thin_stream_hint(run.recording.format, si))}});
    return false;
  }
  return !(si.calibrated && has_raw_stream(run.recording, id.kind));  // the raw stream is calibrated instead
}

}  // namespace

void select_streams(PipelineRun& run) {
  detect_units(run);
  reject_impossible(run);
  std::vector<SensorPlan> accel, mag, gyro;
  for (const auto& [k, v] : run.recording.streams) {
    const SensorId id{static_cast<SensorKind>(k.first), k.second};
    if (id.kind == SensorKind::kGyro) {
      if (run.wanted(SensorKind::kGyro) && usable(run, id, v)) gyro.push_back(SensorPlan{id});
      continue;
    }
    if (!usable(run, id, v)) continue;
    (id.kind == SensorKind::kAccel ? accel : mag).push_back(SensorPlan{id});
  }
  // Poses the source averaged already (PSP channels 4–6, AccRaw.mat) replace the samples.
  for (const GivenFeature& g : run.recording.features) {
    const SensorId id{SensorKind::kAccel, g.id.instance};
    auto it = std::find_if(accel.begin(), accel.end(), [&](const SensorPlan& p) { return p.id == id; });
    if (it == accel.end()) it = accel.insert(accel.end(), SensorPlan{id});
    it->given_points = true;
  }
  run.plans.clear();
  // The gyro needs its accelerometer's holds and fit: fitted, not reported, when not asked for.
  if (!run.wanted(SensorKind::kAccel) && !gyro.empty())
    for (SensorPlan& p : accel) p.reported = false;
  if (run.wanted(SensorKind::kAccel) || !gyro.empty()) run.plans.insert(run.plans.end(), accel.begin(), accel.end());
  if (run.wanted(SensorKind::kMag)) run.plans.insert(run.plans.end(), mag.begin(), mag.end());
  run.plans.insert(run.plans.end(), gyro.begin(), gyro.end());
}

}  // namespace imucal::stages
