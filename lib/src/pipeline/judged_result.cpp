// A fit a host made from its own data, through the same judge and result stages as an input.

#include "imucal/pipeline.hpp"

namespace imucal {

InputResult judged_result(const Registry& registry, SensorResult fit, std::span<const Vec3> raw_mag, const std::string& input,
                          const std::string& format) {
  PipelineRun run;
  run.registry = &registry;
  run.result.imucal_version = std::string(version());
  run.result.input = input;
  run.result.format = format;
  const SensorId id = fit.calibration.sensor;
  if (id.kind == SensorKind::kMag) {
    std::vector<Sample>& v = run.recording.streams[stream_key(id)];
    v.reserve(raw_mag.size());
    for (std::size_t i = 0; i < raw_mag.size(); ++i) v.push_back(Sample{static_cast<std::int64_t>(i), id, raw_mag[i]});
  }
  run.result.calibrations.push_back(std::move(fit));
  stages::judge(run);
  return stages::result(run);
}

}  // namespace imucal
