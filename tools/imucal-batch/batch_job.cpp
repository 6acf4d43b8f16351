#include "batch_job.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <map>

namespace imucal::batch {

namespace {

std::string sensor_name(SensorId id) { return std::string(to_string(id.kind)) + std::to_string(id.instance); }

bool wanted(const JobOptions& o, SensorKind k) {
  if (o.sensors.empty()) return k != SensorKind::kGyro;
  return std::find(o.sensors.begin(), o.sensors.end(), k) != o.sensors.end();
}

}  // namespace

JobResult run_job(const Registry& registry, const std::string& path, const JobOptions& options) {
  JobResult jr;
  InputResult& r = jr.result;
  r.imucal_version = std::string(version());
  r.input = path;
  SampleBuffer buf;
  ReaderOptions ro = options.reader;
  if (!ro.sensor && options.sensors.size() == 1) ro.sensor = options.sensors[0];
  auto fmt_name = read_file(registry, path, buf, ro, options.format);
  if (!fmt_name) {
    jr.fatal = fmt_name.error().message;
    return jr;
  }
  r.format = *fmt_name;
  for (const auto& w : buf.warnings()) r.warnings.push_back(w);
  if (buf.warning_count() > buf.warnings().size()) {
    r.warnings.push_back(fmt::format("... and {} more problems of the same kinds", buf.warning_count() - buf.warnings().size()));
  }
  if (!buf.fatal().empty()) {
    // Data before the damage is still used, but say where it stopped.
    if (buf.samples().empty() && buf.features().empty()) {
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
  std::map<std::pair<int, int>, std::vector<Sample>> by_id;
  for (const Sample& s : buf.samples()) by_id[{static_cast<int>(s.id.kind), s.id.instance}].push_back(s);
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
    }
  }
  if (wanted(options, SensorKind::kMag)) {
    for (const SensorId id : mag_ids) {
      MagTaskOptions mo = options.mag;
      if (!decal_for(id, &mo.decalibrate)) continue;
      auto res = calibrate_mag(registry, by_id[{static_cast<int>(SensorKind::kMag), id.instance}], mo);
      if (res) {
        res->calibration.sensor = id;
        r.calibrations.push_back(std::move(*res));
      } else {
        r.failures.push_back({id, res.error()});
      }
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
