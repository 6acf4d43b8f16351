// --combine: several logs of one vehicle into one result. Each log is read, placed and dated,
// its streams selected and its firmware calibration undone on its own; the compasses are matched
// across logs (device id, else instance); each compass's flight data of every log (its own WMM
// vector, attitude, current or throttle, and its lag from its own fit) are pooled into one fit.
// The figures along a flight (heading, compass check, plots) are the first log's.

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "imucal/flight_mag.hpp"
#include "imucal/pipeline.hpp"
#include "pipeline/combine_match.hpp"
#include "pipeline/flight_fit.hpp"
#include "pipeline/log_calibration.hpp"

namespace imucal {

namespace {

Expected<void> check_options(const std::vector<std::string>& paths, PipelineOptions* o, std::vector<std::string>* notes) {
  if (paths.size() < 2) return make_error(ErrorCode::kInvalidArgument, "--combine joins several logs of one vehicle: give two or more");
  for (SensorKind k : o->sensors)
    if (k != SensorKind::kMag)
      return make_error(ErrorCode::kInvalidArgument,
                        fmt::format("--combine pools the magnetometer's flight fits only; the {} is calibrated from one session's holds: "
                                    "calibrate it from one log (without --combine), or give --sensors mag", to_string(k)));
  if (o->sensors.empty()) notes->push_back("--combine: only the magnetometers are combined (accelerometers are calibrated from one log)");
  o->sensors = {SensorKind::kMag};
  if (o->mag_method == "sphere")
    return make_error(ErrorCode::kInvalidArgument, "--combine pools flight (vector) fits; --method sphere fits one tumble: run it on that log alone");
  if (o->decal_params)
    return make_error(ErrorCode::kInvalidArgument, "--combine undoes each log's own calibration from its own parameters; --decal-params names one");
  if (!o->gyro_file.empty()) return make_error(ErrorCode::kInvalidArgument, "--combine: --gyro-file belongs to one recording");
  if (o->mag.raw_unit != "gauss")
    return make_error(ErrorCode::kInvalidArgument, "--combine: the flight fit needs readings in gauss, not " + o->mag.raw_unit);
  return {};
}

// One log up to its fit: read, position and date, streams, its calibration undone.
Expected<PipelineRun> prepare(const Registry& registry, const std::string& path, const PipelineOptions& o) {
  PipelineRun run;
  run.registry = &registry;
  run.options = o;
  if (auto r = stages::read(run, path); !r) return r.error();
  if (auto p = stages::position_and_date(run); !p) return make_error(p.error().code, path + ": " + p.error().message);
  stages::select_streams(run);
  stages::decalibrate(run);
  for (const SensorFailure& f : run.result.failures)
    return make_error(f.error.code, fmt::format("--combine: {}: {}: {}", path, sensor_name(f.sensor), f.error.message));
  if (!run.result.field)
    return make_error(ErrorCode::kInsufficientData, path + ": the flight fit needs the WMM vector (no GPS fix and no --lat/--lon)");
  if (run.recording.attitude.empty()) return make_error(ErrorCode::kInsufficientData, path + ": the flight fit needs the log's attitude (none logged)");
  return run;
}

Vec3 field_of(const PipelineRun& run) {
  const ExpectedField& f = *run.result.field;
  return Vec3(f.X_nT, f.Y_nT, f.Z_nT) * 1e-5;
}

// One compass of every log pooled: each log's fit alone (its lag, and what it determines
// alone), then the shared fit at those lags.
Expected<SensorResult> fit_group(const std::vector<PipelineRun>& runs, const detail::CompassGroup& g) {
  std::vector<std::vector<Sample>> raw(runs.size());
  std::vector<FlightMagInput> inputs;
  std::vector<double> lags;
  std::vector<FlightLogPart> parts;
  std::vector<SensorFrame> frames;
  std::vector<std::string> notes;
  for (std::size_t r = 0; r < runs.size(); ++r) {
    const PipelineRun& run = runs[r];
    const SensorPlan& plan = run.plans[g.plan_of[r]];
    auto frame = detail::raw_frame(run, plan.id);
    if (!frame) return make_error(frame.error().code, fmt::format("{}: {}: {}", run.recording.path, sensor_name(plan.id), frame.error().message));
    // One fit in the compass's axes: every log must turn them into the body frame alike.
    if (r > 0 && (frame->body_from_raw - frames[0].body_from_raw).cwiseAbs().maxCoeff() > 1e-6)
      return make_error(ErrorCode::kInvalidArgument,
                        fmt::format("{}: {}: the firmware turns this compass otherwise than in {} ({} against {}): --combine pools logs "
                                    "of one mounting; combine the logs after the change alone",
                                    run.recording.path, sensor_name(plan.id), runs[0].recording.path,
                                    frame->source.empty() ? "no rotation" : frame->source, frames[0].source.empty() ? "no rotation" : frames[0].source));
    frames.push_back(*frame);
    raw[r] = run.recording.stream(plan.id);
    std::vector<std::string> n;
    if (plan.decal) detail::undo_firmware(run.recording, *plan.decal, &raw[r], &n);
    for (const std::string& x : n) notes.push_back(run.recording.path + ": " + x);
    FlightMagInput in;
    in.mag = raw[r], in.attitude = run.recording.attitude, in.current = run.recording.current, in.throttle = run.recording.throttle;
    in.field_ned_gauss = field_of(run);
    in.body_from_raw = frame->body_from_raw;
    if (auto log_cal = detail::log_mag_calibration(run, plan.id)) {
      in.log_calibration = log_cal->affine;
      in.log_per_unit = log_cal->per_unit;
      in.log_per_unit_source = log_cal->source;
    }
    inputs.push_back(in);
    auto alone = calibrate_mag_flight(inputs.back());
    if (!alone) return make_error(alone.error().code, fmt::format("{}: {}: {}", run.recording.path, sensor_name(plan.id), alone.error().message));
    lags.push_back(alone->lag_s);
    FlightLogPart p;
    p.input = run.recording.path;
    p.device_id = detail::compass_device_id(run.recording, plan.id);
    p.instance = plan.id.instance;
    p.attitude_source = run.recording.attitude_source;
    p.field_model = run.result.field->model;
    p.field_ned_gauss = field_of(run);
    p.lag_s = alone->lag_s;
    p.samples_used = alone->samples_used;
    p.determined_alone = alone->determined;
    p.sigma_alone = alone->sigma;
    parts.push_back(std::move(p));
  }
  auto pooled = calibrate_mag_flights(inputs, lags);
  const SensorId id = runs[0].plans[g.plan_of[0]].id;
  if (!pooled) return make_error(pooled.error().code, sensor_name(id) + ": " + pooled.error().message);
  SensorResult res = detail::flight_sensor_result(*pooled, runs[0], id);
  res.calibration.frame = frames[0];
  // A log alone with the current but the pool on throttle (another log has no current): its
  // σ alone are of another unit; keep them only for the terms both share (b, s).
  for (FlightLogPart& p : parts) p.sigma_alone.resize(std::min(p.sigma_alone.size(), res.calibration.params.size()), 0.0);
  res.flight->inputs = std::move(parts);
  res.warnings.insert(res.warnings.end(), notes.begin(), notes.end());
  res.method_reason = fmt::format("--combine: {} logs pooled", runs.size());
  const Affine none;
  res.before = detail::flight_magnitude_residuals(raw[0], none, res.target.value, runs[0].recording);
  res.after = detail::flight_magnitude_residuals(raw[0], res.calibration.affine, res.target.value, runs[0].recording,
                                                 pooled->interference_source, pooled->per_unit_gauss, lags[0]);
  if (runs[0].plans[g.plan_of[0]].decal)
    res.autopilot = detail::flight_magnitude_residuals(runs[0].recording.stream(id), none, res.target.value, runs[0].recording);
  return res;
}

}  // namespace

Expected<InputResult> calibrate_combined(const Registry& registry, const std::vector<std::string>& paths, const PipelineOptions& options) {
  PipelineOptions o = options;
  std::vector<std::string> notes;
  if (auto c = check_options(paths, &o, &notes); !c) return c.error();
  std::vector<PipelineRun> runs;
  PipelineOptions quiet = o;
  quiet.status = nullptr;  // one line per log, not each stage's
  for (const std::string& path : paths) {
    if (o.status) o.status(fmt::format("reading {} ({} of {})", path, runs.size() + 1, paths.size()));
    auto run = prepare(registry, path, quiet);
    if (!run) return run.error();
    runs.push_back(std::move(*run));
  }
  auto groups = detail::match_compasses(runs);
  if (!groups) return groups.error();
  PipelineRun& ref = runs[0];
  std::vector<SensorResult> results;
  for (const detail::CompassGroup& g : *groups) {
    if (o.status) o.status("calibrating " + sensor_name(ref.plans[g.plan_of[0]].id) + " from " + std::to_string(runs.size()) + " logs");
    auto res = fit_group(runs, g);
    if (!res) return res.error();
    results.push_back(std::move(*res));
  }
  // The first log's figures: its throttle stands in for the current when the pool followed it.
  for (const SensorResult& s : results)
    if (s.flight && s.flight->interference_source == "throttle" && !ref.recording.current.empty()) {
      ref.recording.current.clear();
      for (const ThrottleSample& t : ref.recording.throttle) ref.recording.current.push_back({t.t_us, t.throttle});
      break;
    }
  ref.result.calibrations = std::move(results);
  ref.result.combined_inputs = paths;
  ref.result.warnings.insert(ref.result.warnings.begin(), notes.begin(), notes.end());
  // The other logs' warnings, each once (the same reader note of every log is said by the first).
  for (std::size_t r = 1; r < runs.size(); ++r)
    for (const std::string& w : runs[r].result.warnings)
      if (std::find(ref.result.warnings.begin(), ref.result.warnings.end(), w) == ref.result.warnings.end())
        ref.result.warnings.push_back(runs[r].recording.path + ": " + w);
  stages::judge(ref);
  stages::plot_data(ref);
  stages::compasses(ref);
  return stages::result(ref);
}

}  // namespace imucal
