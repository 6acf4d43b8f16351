// Stage fit: the accelerometer from its feature points, the magnetometer from every sample,
// each with its firmware calibration undone first.

#include <chrono>

#include "imucal/pipeline.hpp"

namespace imucal::stages {

namespace {

Expected<SensorResult> fit_one(PipelineRun& run, SensorPlan& plan) {
  const Registry& registry = *run.registry;
  if (plan.id.kind == SensorKind::kMag) {
    MagTaskOptions mo = run.options.mag;
    mo.decalibrate = plan.decal;
    return calibrate_mag(registry, run.recording.stream(plan.id), mo);
  }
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
    if (run.options.status) run.options.status("calibrating " + sensor_name(plan.id));
    const auto t0 = Clock::now();
    Expected<SensorResult> res = fit_one(run, plan);
    if (res) {
      res->calibration.sensor = plan.id;
      attach_rejected(run, &*res);
      run.result.calibrations.push_back(std::move(*res));
    } else {
      SensorFailure f{plan.id, res.error()};
      if (run.options.diagnostics || run.options.plots) f.detection = plan.detection;
      run.result.failures.push_back(std::move(f));
      plan.failed = true;
    }
    run.timings_ms.emplace_back("calibrate " + sensor_name(plan.id),
                                std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
}

}  // namespace imucal::stages
