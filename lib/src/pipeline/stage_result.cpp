// Stage result: each calibrated sensor's firmware slot and device id from the log, and a
// reason when there was nothing to calibrate at all.

#include <algorithm>
#include <fmt/format.h>

#include "imucal/device_slot.hpp"
#include "imucal/pipeline.hpp"

namespace imucal::stages {

namespace {

// PX4 and ArduPilot match a slot to a sensor by device id.
void attach_devices(const Recording& rec, InputResult* r) {
  if (!rec.firmware_kind()) return;
  for (SensorResult& s : r->calibrations)
    if (std::any_of(rec.stream_list.begin(), rec.stream_list.end(), [&](const StreamInfo& si) { return si.id == s.calibration.sensor; }))
      s.device = stream_device(rec, s.calibration.sensor);
}

}  // namespace

InputResult result(PipelineRun& run) {
  InputResult& r = run.result;
  if (r.calibrations.empty() && r.failures.empty() && r.thermal.empty() && r.thermal_refused.empty()) {
    std::string have;
    for (const auto& [k, v] : run.recording.streams)
      have += fmt::format(" {}{}({} samples)", to_string(static_cast<SensorKind>(k.first)), k.second, v.size());
    r.failures.push_back({SensorId{}, Error{ErrorCode::kInsufficientData,
                                            "nothing to calibrate: no accelerometer or magnetometer data" +
                                                (have.empty() ? std::string() : " (found" + have + ")")}});
  }
  attach_devices(run.recording, &r);
  return std::move(r);
}

}  // namespace imucal::stages

namespace imucal {

std::optional<DeviceSlot> stream_device(const Recording& rec, SensorId id) {
  const std::optional<Firmware> known = rec.firmware_kind();
  if (!known) return std::nullopt;
  const Firmware fw = *known;
  std::optional<DeviceSlot> d;
  for (const StreamInfo& si : rec.stream_list) {
    if (!(si.id == id)) continue;
    // ArduPilot logs its compasses corrected and the reader recovers the raw (the stream then
    // reads raw): MAG, MAG2, MAG3 are still compass slots 0, 1, 2.
    const bool slot_known = si.calibrated || (fw == Firmware::kArduPilot && si.id.kind == SensorKind::kMag);
    d = find_device_slot(rec.params, fw, si.id.kind, si.device_id, slot_known ? log_slot(rec, si) : -1);
    if (d) d->source = si.source + (si.source_instance ? " #" + std::to_string(si.source_instance) : "") + ": " + d->source;
  }
  return d;
}

}  // namespace imucal
