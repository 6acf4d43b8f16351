// Stage judge: coverage, firmware checks, uncertainty in degrees and advice per calibration.

#include "imucal/pipeline.hpp"

namespace imucal::stages {

namespace {

// What the judge compares against: the accelerometer's points, the magnetometer's samples, raw.
std::vector<Vec3> raw_readings(const PipelineRun& run, const SensorResult& s) {
  std::vector<Vec3> raw;
  if (s.calibration.sensor.kind == SensorKind::kAccel) {
    for (const PointReport& p : s.points) raw.push_back(p.point.mean);
    return raw;
  }
  const std::vector<Sample>& v = run.recording.stream(s.calibration.sensor);
  const FirmwareCalibration* fc = run.decal_of(s.calibration.sensor);
  raw.reserve(v.size());
  for (const Sample& x : v) raw.push_back(fc ? fc->to_raw(x.value) : x.value);
  return raw;
}

}  // namespace

void judge(PipelineRun& run) {
  InputResult& r = run.result;
  QualityContext qc;
  qc.field = r.field;
  qc.registry = run.registry;
  if (r.dip) qc.measured_inclination_deg = r.dip->mean_deg - 90;
  for (SensorResult& s : r.calibrations) {
    if (s.calibration.sensor.kind == SensorKind::kGyro) continue;
    qc.device = s.device ? s.device : stream_device(run.recording, s.calibration.sensor);  // the messages name its slot
    s.quality = assess(s, raw_readings(run, s), qc);
  }
}

}  // namespace imucal::stages
