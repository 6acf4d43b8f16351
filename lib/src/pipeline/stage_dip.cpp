// Stage dip: the angle between calibrated gravity and calibrated field in each still pose of the
// first accelerometer and magnetometer calibrated. Without a position it gives the inclination
// the judge stage uses, so it runs before the judge.

#include "imucal/pipeline.hpp"

namespace imucal::stages {

void dip(PipelineRun& run) {
  InputResult& r = run.result;
  const SensorResult* acc = nullptr;
  const SensorResult* mag = nullptr;
  for (const SensorResult& s : r.calibrations) {
    if (s.calibration.sensor.kind == SensorKind::kAccel && acc == nullptr) acc = &s;
    if (s.calibration.sensor.kind == SensorKind::kMag && mag == nullptr) mag = &s;
  }
  if (acc == nullptr || mag == nullptr) return;
  const SensorId id = mag->calibration.sensor;
  r.dip = measure_dip(*acc, *mag, run.recording.stream(id), run.decal_of(id));
  if (r.dip && r.field) r.dip->expected_deg = 90 + r.field->I_deg;
}

}  // namespace imucal::stages
