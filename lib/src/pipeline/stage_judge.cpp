// Stage judge: coverage, firmware checks, uncertainty in degrees and advice per calibration.

#include <algorithm>

#include "detail/robust_stats.hpp"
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
  // assess() reads a magnetometer's readings only through the coverage checks' even thinning
  // (quality.cpp mag_coverage_checks, 200000 there): the readings it would pick when thinning them again
  // picks them all, else every reading (no copy of a 1.8M-sample flight).
  constexpr std::size_t kCoverageSamples = 200000;
  std::size_t every = detail::subsample_stride(v.size(), kCoverageSamples);
  if (detail::subsample_stride((v.size() + every - 1) / every, kCoverageSamples) != 1) every = 1;
  raw.reserve(v.size() / every + 1);
  for (std::size_t i = 0; i < v.size(); i += every) raw.push_back(fc ? fc->to_raw(v[i].value) : v[i].value);
  return raw;
}

}  // namespace

void judge(PipelineRun& run) {
  InputResult& r = run.result;
  QualityContext qc;
  qc.field = r.field;
  qc.registry = run.registry;
  qc.threads = std::max(1u, run.options.mag.solver_options.threads);
  if (r.dip) qc.measured_inclination_deg = r.dip->mean_deg - 90;
  for (SensorResult& s : r.calibrations) {
    if (s.calibration.sensor.kind == SensorKind::kGyro) continue;
    qc.device = s.device ? s.device : stream_device(run.recording, s.calibration.sensor);  // the messages name its slot
    s.quality = assess(s, raw_readings(run, s), qc);
  }
}

}  // namespace imucal::stages
