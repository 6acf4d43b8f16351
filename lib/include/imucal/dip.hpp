#pragma once
/// @file dip.hpp
/// The dip: the angle between calibrated gravity and field over still poses.

#include <optional>
#include <span>

#include "imucal/export.hpp"
#include "imucal/firmware_params.hpp"
#include "imucal/input_result.hpp"

namespace imucal {

/// The dip from a recording: in each still pose of `accel` (its points' spans), the angle
/// between calibrated gravity and the calibrated field averaged over the same span of `mag`
/// (samples as logged; `undo` is the firmware calibration to take off first, may be null).
/// The mean is 90° + the inclination. Nothing with fewer than 3 poses holding 3 samples each.
IMUCAL_EXPORT std::optional<DipReport> measure_dip(const SensorResult& accel, const SensorResult& mag,
                                                   std::span<const Sample> mag_logged, const FirmwareCalibration* undo);

}  // namespace imucal
