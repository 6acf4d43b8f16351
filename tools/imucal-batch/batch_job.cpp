#include "batch_job.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <span>
#include <map>

namespace imucal::batch {

namespace {

// Keeps each sensor's samples in its own vector as they arrive (no copy, no regrouping).
class StreamSink final : public SampleBuffer {
 public:
  using Key = std::pair<int, int>;
  void on_sample(const Sample& s) override { stream(s.id).push_back(s); }
  void on_samples(std::span<const Sample> v) override {
    for (const Sample& s : v) stream(s.id).push_back(s);
  }
  void on_size_hint(std::size_t n) override { hint_ = n; }
  std::map<Key, std::vector<Sample>>& streams() { return streams_; }
  std::size_t count() const {
    std::size_t n = 0;
    for (const auto& [k, v] : streams_) n += v.size();
    return n;
  }

 private:
  std::vector<Sample>& stream(SensorId id) {
    const Key k{static_cast<int>(id.kind), id.instance};
    if (last_ == nullptr || k != last_key_) {
      last_key_ = k;
      last_ = &streams_[k];
      if (last_->empty() && hint_ > 0) last_->reserve(hint_);
    }
    return *last_;
  }
  std::map<Key, std::vector<Sample>> streams_;
  Key last_key_{-1, -1};
  std::vector<Sample>* last_ = nullptr;
  std::size_t hint_ = 0;
};

std::string sensor_name(SensorId id) { return std::string(to_string(id.kind)) + std::to_string(id.instance); }

bool wanted(const JobOptions& o, SensorKind k) {
  if (o.sensors.empty()) return k != SensorKind::kGyro;
  return std::find(o.sensors.begin(), o.sensors.end(), k) != o.sensors.end();
}

}  // namespace

JobResult run_job(const Registry& registry, const std::string& path, const JobOptions& options,
                  const std::function<void(const std::string&)>& status) {
  auto say = [&](const std::string& what) {
    if (status) status(what);
  };
  JobResult jr;
  using Clock = std::chrono::steady_clock;
  auto t0 = Clock::now();
  std::vector<std::pair<std::string, double>> timings;
  auto lap = [&](const std::string& what) {
    const auto t = Clock::now();
    timings.emplace_back(what, std::chrono::duration<double, std::milli>(t - t0).count());
    t0 = t;
  };
  InputResult& r = jr.result;
  r.imucal_version = std::string(version());
  r.input = path;
  StreamSink buf;
  ReaderOptions ro = options.reader;
  if (!ro.sensor && options.sensors.size() == 1) ro.sensor = options.sensors[0];
  if (!options.sensors.empty()) {
    // Decode only what is asked for (the gyro helps hold detection, so it comes with accel).
    ro.sensors = 0;
    for (SensorKind k : options.sensors) {
      ro.sensors |= 1u << static_cast<unsigned>(k);
      if (k == SensorKind::kAccel) ro.sensors |= 1u << static_cast<unsigned>(SensorKind::kGyro);
    }
  }
  {
    std::error_code ec;
    const auto size = std::filesystem::file_size(path, ec);
    say(ec ? std::string("reading") : fmt::format("reading {:.1f} MB", static_cast<double>(size) / 1e6));
  }
  auto fmt_name = read_file(registry, path, buf, ro, options.format);
  if (!fmt_name) {
    jr.fatal = fmt_name.error().message;
    return jr;
  }
  r.format = *fmt_name;
  lap("read " + std::to_string(buf.count()) + " samples");
  for (const auto& w : buf.warnings()) r.warnings.push_back(w);
  if (buf.warning_count() > buf.warnings().size()) {
    r.warnings.push_back(fmt::format("... and {} more problems of the same kinds", buf.warning_count() - buf.warnings().size()));
  }
  if (!buf.fatal().empty()) {
    // Data before the damage is still used, but say where it stopped.
    if (buf.count() == 0 && buf.features().empty()) {
      jr.fatal = path + ": " + buf.fatal();
      return jr;
    }
    r.warnings.push_back("stopped reading: " + buf.fatal());
  }
  std::vector<Sample> gyro_extra;
  if (!options.gyro_file.empty()) {
    SampleBuffer gb;
    ReaderOptions go = options.reader;
    go.sensor = SensorKind::kGyro;
    auto g = read_file(registry, options.gyro_file, gb, go, {});
    if (!g) {
      jr.fatal = g.error().message;
      return jr;
    }
    if (!gb.fatal().empty()) {
      jr.fatal = options.gyro_file + ": " + gb.fatal();
      return jr;
    }
    for (const Sample& s : gb.samples())
      if (s.id.kind == SensorKind::kGyro) gyro_extra.push_back(s);
  }

  // Which sensors are there.
  std::map<std::pair<int, int>, std::vector<Sample>>& by_id = buf.streams();
  if (!gyro_extra.empty()) by_id[{static_cast<int>(SensorKind::kGyro), 0}] = gyro_extra;
  std::map<int, std::vector<GivenFeature>> given;
  for (const GivenFeature& g : buf.features()) given[g.id.instance].push_back(g);

  auto decal_for = [&](SensorId id, std::optional<FirmwareCalibration>* out) -> bool {
    if (!options.decal_params) return true;
    SensorId want{id.kind, options.decal_instance};
    auto fc = firmware_calibration(*options.decal_params, want);
    if (!fc) {
      r.failures.push_back({id, Error{fc.error().code, "--decal-params: " + fc.error().message}});
      return false;
    }
    for (const auto& w : fc->warnings) r.warnings.push_back(sensor_name(id) + ": " + w);
    *out = *fc;
    return true;
  };

  std::vector<SensorId> accel_ids, mag_ids;
  for (const auto& [k, v] : by_id) {
    (void)v;
    const SensorId id{static_cast<SensorKind>(k.first), k.second};
    if (id.kind == SensorKind::kAccel) accel_ids.push_back(id);
    if (id.kind == SensorKind::kMag) mag_ids.push_back(id);
  }
  for (const auto& [inst, v] : given) {
    (void)v;
    const SensorId id{SensorKind::kAccel, inst};
    if (std::find(accel_ids.begin(), accel_ids.end(), id) == accel_ids.end()) accel_ids.push_back(id);
  }

  if (wanted(options, SensorKind::kAccel)) {
    for (const SensorId id : accel_ids) {
      say("calibrating " + sensor_name(id));
      AccelTaskOptions ao = options.accel;
      if (!decal_for(id, &ao.decalibrate)) continue;
      Expected<SensorResult> res = make_error(ErrorCode::kInsufficientData, "");
      if (given.count(id.instance)) {
        // The source averaged the poses already (PSP channels 4–6, AccRaw.mat).
        res = calibrate_accel_points(registry, from_given(given[id.instance]), ao);
      } else {
        const auto& acc = by_id[{static_cast<int>(SensorKind::kAccel), id.instance}];
        const auto git = by_id.find({static_cast<int>(SensorKind::kGyro), id.instance});
        const std::vector<Sample> none;
        res = calibrate_accel(registry, acc, git != by_id.end() ? git->second : none, ao);
      }
      if (res) {
        res->calibration.sensor = id;
        r.calibrations.push_back(std::move(*res));
      } else {
        r.failures.push_back({id, res.error()});
      }
      lap("calibrate " + sensor_name(id));
    }
  }
  if (wanted(options, SensorKind::kMag)) {
    for (const SensorId id : mag_ids) {
      say("calibrating " + sensor_name(id));
      MagTaskOptions mo = options.mag;
      if (!decal_for(id, &mo.decalibrate)) continue;
      auto res = calibrate_mag(registry, by_id[{static_cast<int>(SensorKind::kMag), id.instance}], mo);
      if (res) {
        res->calibration.sensor = id;
        r.calibrations.push_back(std::move(*res));
      } else {
        r.failures.push_back({id, res.error()});
      }
      lap("calibrate " + sensor_name(id));
    }
  }
  if (r.calibrations.empty() && r.failures.empty()) {
    std::string have;
    for (const auto& [k, v] : by_id)
      have += fmt::format(" {}{}({} samples)", to_string(static_cast<SensorKind>(k.first)), k.second, v.size());
    r.failures.push_back({SensorId{}, Error{ErrorCode::kInsufficientData,
                                            "nothing to calibrate: no accelerometer or magnetometer data" +
                                                (have.empty() ? std::string() : " (found" + have + ")")}});
  }

  // Text table.
  std::string& t = jr.text;
  t += fmt::format("{} [{}]\n", path, r.format);
  for (const SensorResult& s : r.calibrations) t += s.brief();
  for (const SensorFailure& f : r.failures) {
    t += fmt::format("  {}: FAILED: {}\n", sensor_name(f.sensor), f.error.message);
  }
  if (!r.warnings.empty()) {
    t += fmt::format("  {} warning{}:\n", r.warnings.size(), r.warnings.size() == 1 ? "" : "s");
    const std::size_t show = options.verbose ? r.warnings.size() : std::min<std::size_t>(r.warnings.size(), 5);
    for (std::size_t i = 0; i < show; ++i) t += "    " + path + ": " + r.warnings[i] + "\n";
    if (show < r.warnings.size()) t += fmt::format("    ... {} more (-v shows all; all are in the JSON)\n", r.warnings.size() - show);
  }
  if (options.verbose) {
    t += "  time:";
    for (const auto& [what, ms] : timings) t += fmt::format(" {} {:.1f} ms;", what, ms);
    t += "\n";
    for (const SensorResult& s : r.calibrations) {
      t += fmt::format("  {} solver: {}\n", sensor_name(s.calibration.sensor), s.summary.brief());
      for (const PointReport& p : s.points) {
        t += fmt::format("    point {:>11} n={:<5} pitch {:7.2f} roll {:8.2f}  |a|-g {:+.5f} -> {:+.5f}\n", p.point.label,
                         p.point.count, p.pitch_deg, p.roll_deg, p.residual_before, p.residual_after);
      }
    }
  }
  return jr;
}

}  // namespace imucal::batch
