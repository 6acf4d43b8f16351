#pragma once
/// @file device_slot.hpp
/// Which firmware calibration slot a sensor belongs to. PX4 and ArduPilot match a slot to a
/// sensor by its driver's device id (CAL_ACCn_ID, INS_ACC_ID, COMPASS_DEV_ID), not by index:
/// a parameter file without the id, or with the wrong slot, calibrates nothing or another sensor.

#include <cstdint>
#include <optional>
#include <string>

#include "imucal/export.hpp"
#include "imucal/firmware_params.hpp"
#include "imucal/types.hpp"

namespace imucal {

/// A sensor's identity as a firmware knows it.
struct DeviceSlot {
  Firmware firmware = Firmware::kPx4;  ///< whose numbering device_id and slot are in
  std::uint32_t device_id = 0;         ///< the driver's device id (0: unknown)
  int slot = -1;                       ///< calibration slot, 0-based (CAL_ACC0, INS_ACC / COMPASS_*); -1 unknown
  std::string source;                  ///< how it was found, for the report ("the stream's device id, which CAL_ACC0_ID holds")
};

/// The parameter that holds the device id of `slot` (0-based): PX4 `CAL_ACC0_ID`,
/// `CAL_MAG0_ID`; ArduPilot `INS_ACC_ID`, `INS_ACC2_ID`, `COMPASS_DEV_ID`, `COMPASS_DEV_ID2`.
IMUCAL_EXPORT std::string device_id_param(Firmware firmware, SensorKind kind, int slot);

/// The slot whose device-id parameter equals `device_id` (slots 0..7 searched), or -1.
IMUCAL_EXPORT int slot_of_device(const ParamSet& params, Firmware firmware, SensorKind kind, std::uint32_t device_id);

/// The slot whose parameters the firmware applied to a calibrated stream: the one holding its
/// device id when it has one, else the slot numbered like the stream (`source_instance`).
IMUCAL_EXPORT int calibrated_slot(const ParamSet& params, Firmware firmware, SensorKind kind, std::uint32_t device_id,
                                  int source_instance);

/// The slot and device id of a stream from a log. `stream_device_id` is what the stream
/// carries (ULog device_id, 0 if none); `calibrated_slot` is the slot whose parameters the
/// firmware applied to the stream (its source instance), or -1 for a raw stream.
/// The slot is the one whose id parameter matches; else the calibrated slot; else the first
/// slot whose id is 0 (where the firmware would put a new sensor). Nothing when neither an id
/// nor a slot can be found.
IMUCAL_EXPORT std::optional<DeviceSlot> find_device_slot(const ParamSet& params, Firmware firmware, SensorKind kind,
                                                        std::uint32_t stream_device_id, int calibrated_slot);

}  // namespace imucal
