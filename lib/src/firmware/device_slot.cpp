#include "imucal/device_slot.hpp"

#include <cmath>

namespace imucal {

namespace {
constexpr int kSlotsSearched = 8;  // ArduPilot numbers COMPASS_DEV_ID..ID8

// A device id as a parameter stores it (int32 on both firmwares; ids above 2^31 wrap).
std::optional<std::uint32_t> id_value(const ParamSet& params, const std::string& name) {
  auto it = params.find(name);
  if (it == params.end() || !std::isfinite(it->second)) return std::nullopt;
  const double v = std::round(it->second);
  if (v < -2147483648.0 || v > 4294967295.0) return std::nullopt;
  return static_cast<std::uint32_t>(static_cast<std::int64_t>(v));
}
}  // namespace

std::string device_id_param(Firmware firmware, SensorKind kind, int slot) {
  const std::string n = std::to_string(slot);
  const bool acc = kind == SensorKind::kAccel;
  if (firmware == Firmware::kPx4) return std::string(acc ? "CAL_ACC" : kind == SensorKind::kMag ? "CAL_MAG" : "CAL_GYRO") + n + "_ID";
  const std::string k = slot == 0 ? "" : std::to_string(slot + 1);
  if (kind == SensorKind::kMag) return "COMPASS_DEV_ID" + k;
  return std::string(acc ? "INS_ACC" : "INS_GYR") + k + "_ID";
}

int slot_of_device(const ParamSet& params, Firmware firmware, SensorKind kind, std::uint32_t device_id) {
  if (device_id == 0) return -1;
  for (int k = 0; k < kSlotsSearched; ++k)
    if (id_value(params, device_id_param(firmware, kind, k)) == device_id) return k;
  return -1;
}

int calibrated_slot(const ParamSet& params, Firmware firmware, SensorKind kind, std::uint32_t device_id,
                    int source_instance) {
  if (const int s = slot_of_device(params, firmware, kind, device_id); s >= 0) return s;
  return source_instance;
}

std::optional<DeviceSlot> find_device_slot(const ParamSet& params, Firmware firmware, SensorKind kind,
                                           std::uint32_t stream_device_id, int calibrated_slot) {
  DeviceSlot d;
  d.firmware = firmware;
  d.device_id = stream_device_id;
  bool id_from_slot = false;
  if (d.device_id == 0 && calibrated_slot >= 0) {
    // The stream carries no id (DataFlash IMU, tlog RAW_IMU): the slot that calibrated it has one.
    if (auto v = id_value(params, device_id_param(firmware, kind, calibrated_slot)); v && *v != 0) d.device_id = *v, id_from_slot = true;
  }
  // How it was found, in plain words ("the stream's device id, which CAL_MAG0_ID holds").
  d.slot = slot_of_device(params, firmware, kind, d.device_id);
  if (id_from_slot) {
    d.source = "no device id in the stream, so the id of the slot whose calibration the log applied to it";
  } else if (d.slot >= 0) {
    d.source = "the stream's device id, which " + device_id_param(firmware, kind, d.slot) + " holds";
  } else if (calibrated_slot >= 0) {
    d.slot = calibrated_slot;
    d.source = std::string(d.device_id ? "the stream's device id is in no id parameter" : "the stream has no device id") +
               "; the slot whose calibration the log applied to it";
  } else if (d.device_id != 0) {
    for (int k = 0; k < 4 && d.slot < 0; ++k)
      if (id_value(params, device_id_param(firmware, kind, k)) == 0u) d.slot = k;
    d.source = "the stream's device id is in no id parameter" + std::string(d.slot >= 0 ? "; the first free slot in the log" : "");
  }
  if (d.device_id == 0 && d.slot < 0) return std::nullopt;
  return d;
}

}  // namespace imucal
