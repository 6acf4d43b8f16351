#pragma once
// --combine: the compasses of several logs matched to one another (the same vehicle's).

#include <cstdint>
#include <string>
#include <vector>

#include "imucal/pipeline.hpp"

namespace imucal::detail {

/// One compass of the vehicle: its plan in each log (index into that run's plans), in log order.
struct CompassGroup {
  std::uint32_t device_id = 0;        ///< 0: matched by instance (some log names no device ids)
  std::vector<std::size_t> plan_of;   ///< per run, the index of its plan
};

/// The device id of a magnetometer in a log: its stream's, else (ArduPilot, whose MAG instance is
/// the compass slot) COMPASS_DEV_ID* of its slot; 0 when the log names none.
std::uint32_t compass_device_id(const Recording& rec, SensorId id);

/// Every magnetometer of the first log matched in each other log: by device id when every log
/// names one for every compass, else by instance. Error (naming the file) when a log holds a
/// compass another lacks, or other ids: not the same vehicle, or not the same compasses.
Expected<std::vector<CompassGroup>> match_compasses(const std::vector<PipelineRun>& runs);

}  // namespace imucal::detail
