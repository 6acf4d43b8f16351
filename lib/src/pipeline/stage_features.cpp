// Stage feature points: each accelerometer's holds and one point per hold (or the poses its
// source averaged already). A magnetometer is fitted from every sample: nothing to do here.

#include "imucal/pipeline.hpp"

namespace imucal::stages {

void feature_points(PipelineRun& run) {
  for (SensorPlan& plan : run.plans) {
    if (plan.failed || plan.id.kind != SensorKind::kAccel) continue;
    if (plan.given_points) {
      std::vector<GivenFeature> given;
      for (const GivenFeature& g : run.recording.features)
        if (g.id.instance == plan.id.instance) given.push_back(g);
      plan.points = from_given(given);
      continue;
    }
    const std::vector<Sample>& accel = run.recording.stream(plan.id);
    const std::vector<Sample>& gyro = run.recording.stream(SensorId{SensorKind::kGyro, plan.id.instance});
    auto features = accel_features(accel, gyro, run.options.accel.static_options);
    if (!features) {
      SensorFailure f{plan.id, features.error()};
      // The holds found and refused say why (-v, the report's diagnostic page).
      if (run.options.diagnostics || run.options.plots) f.detection = detect_static(accel, gyro, run.options.accel.static_options);
      run.fail(plan, std::move(f));
      continue;
    }
    plan.points = std::move(features->points);
    plan.detection = std::move(features->detection);
  }
}

}  // namespace imucal::stages
