// Stage fit: the accelerometer from its feature points, the magnetometer from every sample,
// each with its firmware calibration undone first; then the gyroscope from the rotations
// between the accelerometer's holds (imu_tk's method), with that accelerometer's calibration.

#include <chrono>

#include "imucal/pipeline.hpp"
#include "pipeline/flight_fit.hpp"

namespace imucal::stages {

namespace {

// The accelerometer plan whose holds and fit the gyro of `instance` uses (same instance, else 0).
const SensorPlan* accel_for(const PipelineRun& run, int instance) {
  const SensorPlan* first = nullptr;
  for (const SensorPlan& p : run.plans) {
    if (p.id.kind != SensorKind::kAccel || p.given_points) continue;
    if (p.id.instance == instance) return &p;
    if (first == nullptr || p.id.instance == 0) first = &p;
  }
  return first;
}

// Where the accelerometer's fit is: its result when reported, else kept in its plan.
std::optional<Affine> accel_fit(const PipelineRun& run, const SensorPlan& acc) {
  if (acc.fitted) return acc.fitted;
  for (const SensorResult& s : run.result.calibrations)
    if (s.calibration.sensor == acc.id) return s.calibration.affine;
  return std::nullopt;
}

Expected<SensorResult> fit_gyro(const PipelineRun& run, const SensorPlan& plan) {
  const SensorPlan* acc = accel_for(run, plan.id.instance);
  const std::string name = sensor_name(plan.id);
  if (acc == nullptr) return make_error(ErrorCode::kInsufficientData, name + ": needs an accelerometer recorded with it (its holds)");
  const std::optional<Affine> cal = accel_fit(run, *acc);
  if (acc->failed || !acc->detection || !cal)
    return make_error(ErrorCode::kInsufficientData,
                      name + ": needs " + sensor_name(acc->id) + "'s holds and calibration" + (acc->failure.empty() ? "" : ": " + acc->failure));
  std::vector<Sample> gyro = run.recording.stream(plan.id);
  if (plan.decal)
    for (Sample& s : gyro) s.value = plan.decal->to_raw(s.value);
  const std::vector<Sample>& accel = run.recording.stream(acc->id);
  // The accelerometer's stream as its fit saw it (its firmware calibration undone too).
  std::vector<Sample> accel_raw;
  if (acc->decal) {
    accel_raw = accel;
    for (Sample& s : accel_raw) s.value = acc->decal->to_raw(s.value);
  }
  return calibrate_gyro(*run.registry, acc->decal ? accel_raw : accel, gyro, acc->detection->intervals, *cal, run.options.gyro, nullptr);
}

Expected<SensorResult> fit_one(PipelineRun& run, SensorPlan& plan) {
  const Registry& registry = *run.registry;
  if (plan.id.kind == SensorKind::kGyro) return fit_gyro(run, plan);
  if (plan.id.kind == SensorKind::kMag) return detail::fit_mag_by_method(run, plan);
  AccelTaskOptions ao = run.options.accel;
  ao.decalibrate = plan.decal;
  if (!plan.detection) return calibrate_accel_points(registry, plan.points, ao);
  return fit_accel_features(registry, AccelFeatures{*plan.detection, plan.points}, ao);
}

// What select_streams() took from the sensor's streams (accel: its own and the gyro's).
void attach_rejected(const PipelineRun& run, SensorResult* res) {
  const SensorId id = res->calibration.sensor;
  auto add = [&](SensorKind k) {
    if (auto it = run.impossible.find(stream_key(SensorId{k, id.instance})); it != run.impossible.end()) res->rejected.push_back(it->second);
  };
  add(id.kind);
  if (id.kind == SensorKind::kAccel) add(SensorKind::kGyro);
}

}  // namespace

void fit(PipelineRun& run) {
  using Clock = std::chrono::steady_clock;
  for (SensorPlan& plan : run.plans) {
    if (plan.failed) continue;
    if (run.options.status && plan.reported) run.options.status("calibrating " + sensor_name(plan.id));
    const auto t0 = Clock::now();
    Expected<SensorResult> res = fit_one(run, plan);
    if (res && !plan.reported) {
      plan.fitted = res->calibration.affine;
    } else if (res) {
      res->calibration.sensor = plan.id;
      attach_rejected(run, &*res);
      run.result.calibrations.push_back(std::move(*res));
    } else {
      SensorFailure f{plan.id, res.error()};
      if (run.options.diagnostics || run.options.plots) f.detection = plan.detection;
      run.fail(plan, std::move(f));
    }
    run.timings_ms.emplace_back("calibrate " + sensor_name(plan.id),
                                std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
}

}  // namespace imucal::stages
