// The stages in order (Ceres' Solver::Solve shape), and the small types they share.

#include <algorithm>
#include <chrono>

#include "imucal/pipeline.hpp"

namespace imucal {

Vec3 StreamSummary::mean() const { return count ? Vec3(ref + sum / static_cast<double>(count)) : Vec3::Zero(); }

Vec3 StreamSummary::sd() const {
  if (count < 2) return Vec3::Zero();
  const Vec3 m = sum / static_cast<double>(count);
  return ((sq - static_cast<double>(count) * m.cwiseProduct(m)) / static_cast<double>(count - 1)).cwiseMax(0.0).cwiseSqrt();
}

const std::vector<TemperatureReading>& Recording::temperature(SensorId id) const {
  static const std::vector<TemperatureReading> kNone;
  if (auto it = temperatures.find(stream_key(id)); it != temperatures.end()) return it->second;
  if (id.kind == SensorKind::kMag) return kNone;
  const SensorId chip{id.kind == SensorKind::kAccel ? SensorKind::kGyro : SensorKind::kAccel, id.instance};
  auto it = temperatures.find(stream_key(chip));
  return it == temperatures.end() ? kNone : it->second;
}

std::string sensor_name(SensorId id) { return std::string(to_string(id.kind)) + std::to_string(id.instance); }

void PipelineRun::fail(SensorPlan& plan, SensorFailure failure) {
  plan.failed = true;
  if (plan.reported) result.failures.push_back(std::move(failure));
  else plan.failure = failure.error.message;
}

bool PipelineRun::wanted(SensorKind k) const {
  if (options.sensors.empty()) return k != SensorKind::kGyro;
  return std::find(options.sensors.begin(), options.sensors.end(), k) != options.sensors.end();
}

const FirmwareCalibration* PipelineRun::decal_of(SensorId id) const {
  for (const SensorPlan& p : plans)
    if (p.id == id) return p.decal ? &*p.decal : nullptr;
  return nullptr;
}

Expected<InputResult> calibrate_input(const Registry& registry, const std::string& path, const PipelineOptions& options) {
  PipelineRun run;
  run.registry = &registry;
  run.options = options;
  auto t0 = std::chrono::steady_clock::now();
  auto lap = [&](const std::string& what) {
    const auto t = std::chrono::steady_clock::now();
    run.timings_ms.emplace_back(what, std::chrono::duration<double, std::milli>(t - t0).count());
    t0 = t;
  };
  if (auto r = stages::read(run, path); !r) return r.error();
  lap("read " + std::to_string(run.recording.sample_count) + " samples");
  if (auto p = stages::position_and_date(run); !p) return p.error();
  stages::select_streams(run);
  stages::decalibrate(run);
  stages::thermal(run);
  stages::feature_points(run);
  stages::fit(run);
  t0 = std::chrono::steady_clock::now();
  stages::dip(run);
  stages::judge(run);
  stages::plot_data(run);
  stages::compasses(run);
  lap("judge and plot");
  InputResult result = stages::result(run);
  result.timings_ms = std::move(run.timings_ms);
  return result;
}

}  // namespace imucal
