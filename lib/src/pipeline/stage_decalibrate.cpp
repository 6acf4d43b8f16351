// Stage decalibration: the firmware calibration each sensor's data carries, to be undone before
// fitting: from --decal-params when given (each value used recorded), else from the log's own
// parameters for a stream the firmware calibrated.

#include <fmt/format.h>

#include "imucal/device_slot.hpp"
#include "imucal/pipeline.hpp"

namespace imucal::stages {

namespace {

// --decal-params for sensor slot `slot`: the firmware calibration, each value read recorded in
// r->decal_params (file, vehicle, line), and a warning when the file is of another firmware than
// the log.
Expected<FirmwareCalibration> decal_from_file(const DecalParams& d, SensorId slot, const std::string& log_firmware, InputResult* r) {
  auto fc = firmware_calibration(d.params, slot);
  if (!fc) return fc;
  if (!r->decal_params) {
    r->decal_params = DecalReport{d.origin, d.vehicle, std::string(to_string(fc->firmware)), {}, {}};
    const std::optional<Firmware> log_fw = firmware_from_string(log_firmware);
    // A log of neither firmware is named ArduPilot, as the slot numbering takes it (log_slot).
    if (!log_firmware.empty() && log_fw != fc->firmware)
      r->warnings.push_back(fmt::format("--decal-params {} holds {} parameters, but this log is from {}: its calibration is undone "
                                        "with the {} formulas as asked; check that the file belongs to this vehicle",
                                        d.origin, display_name(fc->firmware), display_name(log_fw.value_or(Firmware::kArduPilot)),
                                        display_name(fc->firmware)));
  }
  for (const std::string& name : fc->used) {
    r->decal_params->values[name] = d.params.at(name);
    if (auto it = d.lines.find(name); it != d.lines.end()) r->decal_params->lines[name] = it->second;
  }
  return fc;
}

void from_file(PipelineRun& run, SensorPlan& plan) {
  const PipelineOptions& o = run.options;
  auto fc = decal_from_file(*o.decal_params, SensorId{plan.id.kind, o.decal_instance}, run.recording.firmware(), &run.result);
  if (!fc) {
    run.fail(plan, {plan.id, Error{fc.error().code, "--decal-params: " + fc.error().message}});
    return;
  }
  for (const auto& w : fc->warnings) run.result.warnings.push_back(sensor_name(plan.id) + ": " + w);
  plan.decal = *fc;
}

void from_log(PipelineRun& run, SensorPlan& plan) {
  const Recording& rec = run.recording;
  auto it = rec.info.find(stream_key(plan.id));
  if (it == rec.info.end() || !it->second.calibrated) return;
  const StreamInfo& si = it->second;
  const std::string name = sensor_name(plan.id) + " (" + si.source + (si.source_instance ? " #" + std::to_string(si.source_instance) : "") + ")";
  auto fc = firmware_calibration(rec.params, SensorId{plan.id.kind, log_slot(rec, si)});
  if (!fc) {
    run.fail(plan, {plan.id, Error{fc.error().code, name + " was calibrated by the firmware and the log's parameters "
                                                            "cannot undo it: " + fc.error().message}});
    return;
  }
  run.result.warnings.push_back(name + ": calibrated by the firmware; decalibrated with the log's own parameters (" +
                                std::string(to_string(fc->firmware)) + ")");
  for (const auto& w : fc->warnings) run.result.warnings.push_back(name + ": " + w);
  plan.decal = *fc;
}

}  // namespace

}  // namespace imucal::stages

namespace imucal {
int log_slot(const Recording& rec, const StreamInfo& si) {
  const Firmware f = rec.firmware_kind().value_or(Firmware::kArduPilot);
  // PX4 before 1.12 logs one vehicle_magnetometer without a device id: the primary compass's
  // (CAL_MAG_PRIME; in px4_cubeorange_small.ulg it equals that compass's sensor_mag), not slot 0's.
  if (f == Firmware::kPx4 && si.device_id == 0 && si.source == "vehicle_magnetometer" && si.source_instance == 0)
    if (auto it = rec.params.find("CAL_MAG_PRIME"); it != rec.params.end() && it->second > 0 && it->second < 4294967296.0)
      if (const int s = slot_of_device(rec.params, f, SensorKind::kMag, static_cast<std::uint32_t>(it->second)); s >= 0) return s;
  return calibrated_slot(rec.params, f, si.id.kind, si.device_id, si.source_instance);
}
}  // namespace imucal

namespace imucal::stages {

void decalibrate(PipelineRun& run) {
  undo_thermal_correction(run);
  if (run.options.decal_params)
    for (const auto& w : run.options.decal_params->warnings) run.result.warnings.push_back("--decal-params: " + w);
  for (SensorPlan& plan : run.plans) {
    if (plan.failed) continue;
    if (run.options.decal_params) from_file(run, plan);
    else from_log(run, plan);
  }
}

}  // namespace imucal::stages
