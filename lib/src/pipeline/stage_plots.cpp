// Stage plot data: what the HTML report draws, subsampled: each stream with its holds, the
// magnetometer's residuals, the accelerometer's g = 1 refit, and the diagnostic figures of each
// sensor that failed.

#include "imucal/pipeline.hpp"
#include "detail/robust_stats.hpp"

namespace imucal::stages {

namespace {

constexpr std::size_t kPlotPoints = 3000;

void stream_figures(const std::vector<Sample>& v, const FirmwareCalibration* fc, const SensorResult& s, PlotData* pd) {
  const std::int64_t t_first = v.front().t_us;
  const std::size_t stride = detail::subsample_stride(v.size(), kPlotPoints);
  Affine before;
  if (s.calibration.normalized) before.M /= s.calibration.normalization;
  const double target = s.target.value;
  const bool mag = s.calibration.sensor.kind == SensorKind::kMag;
  for (std::size_t i = 0; i < v.size(); i += stride) {
    const Vec3 raw = fc ? fc->to_raw(v[i].value) : v[i].value;
    pd->t_s.push_back(static_cast<double>(v[i].t_us - t_first) * 1e-6);
    pd->raw.push_back(raw);
    if (!mag) continue;
    pd->res_t_s.push_back(pd->t_s.back());
    pd->res_before.push_back(before.apply(raw).norm() - target);
    pd->res_after.push_back(s.calibration.apply(raw).norm() - target);
    if (fc) pd->res_autopilot.push_back(before.apply(v[i].value).norm() - target);
    pd->directions.push_back(s.calibration.apply(raw).normalized());
  }
  if (s.detection)
    for (const StaticInterval& iv : s.detection->intervals)
      pd->still_s.emplace_back(static_cast<double>(iv.t_begin_us - t_first) * 1e-6, static_cast<double>(iv.t_end_us - t_first) * 1e-6);
  pd->t0_us = t_first;  // the report puts the feature points on this axis
}

// The analysis experiment: the same points fitted with target 1.
void g1_refit(const Registry& registry, const SensorResult& s, AccelTaskOptions g1, PlotData* pd) {
  std::vector<FeaturePoint> pts;
  for (const PointReport& p : s.points) pts.push_back(p.point);
  g1.gravity_mps2 = 1.0;
  g1.decalibrate.reset();
  g1.target_source.clear();
  auto r1 = calibrate_accel_points(registry, pts, g1);
  if (!r1) return;
  for (const PointReport& p : r1->points) {
    pd->pitch_g1_deg.push_back(p.pitch_deg);
    pd->roll_g1_deg.push_back(p.roll_deg);
  }
}

// The diagnostic figures of a sensor that could not be calibrated: the raw stream (subsampled),
// the holds found and refused, and where the readings point (about the centroid for a
// magnetometer, whose offset is not known; as read for an accelerometer).
PlotData failure_plot(const std::vector<Sample>& v, const FirmwareCalibration* fc, SensorKind kind, const StaticDetection* det) {
  PlotData pd;
  pd.t0_us = v.front().t_us;
  const std::size_t stride = detail::subsample_stride(v.size(), kPlotPoints);
  Vec3 centre = Vec3::Zero();
  for (const Sample& x : v) centre += (fc ? fc->to_raw(x.value) : x.value) / static_cast<double>(v.size());
  for (std::size_t i = 0; i < v.size(); i += stride) {
    const Vec3 raw = fc ? fc->to_raw(v[i].value) : v[i].value;
    pd.t_s.push_back(static_cast<double>(v[i].t_us - pd.t0_us) * 1e-6);
    pd.raw.push_back(raw);
    const Vec3 d = kind == SensorKind::kMag ? Vec3(raw - centre) : raw;
    if (d.norm() > 0) pd.directions.push_back(d.normalized());
  }
  auto sec = [&](std::int64_t us) { return static_cast<double>(us - pd.t0_us) * 1e-6; };
  if (det != nullptr) {
    for (const StaticInterval& iv : det->intervals) pd.still_s.emplace_back(sec(iv.t_begin_us), sec(iv.t_end_us));
    for (const RejectedHold& h : det->rejected) pd.rejected_s.emplace_back(sec(h.t_begin_us), sec(h.t_end_us));
  }
  return pd;
}

}  // namespace

void plot_data(PipelineRun& run) {
  if (!run.options.plots) return;
  InputResult& r = run.result;
  for (SensorResult& s : r.calibrations) {
    PlotData pd;
    const SensorId id = s.calibration.sensor;
    const std::vector<Sample>& v = run.recording.stream(id);
    if (!v.empty()) stream_figures(v, run.decal_of(id), s, &pd);
    if (id.kind == SensorKind::kAccel && !s.points.empty()) g1_refit(*run.registry, s, run.options.accel, &pd);
    s.plot = std::move(pd);
  }
  for (SensorFailure& f : r.failures) {
    const std::vector<Sample>& v = run.recording.stream(f.sensor);
    if (v.size() < 2 || f.sensor.kind == SensorKind::kGyro) continue;
    f.plot = failure_plot(v, run.decal_of(f.sensor), f.sensor.kind, f.detection ? &*f.detection : nullptr);
  }
}

}  // namespace imucal::stages
