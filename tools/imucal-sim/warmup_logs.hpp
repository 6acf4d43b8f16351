#pragma once
// A warm-up written as the autopilots log it: a PX4 ULog recorded with the thermal bit of
// SDLOG_PROFILE (raw sensor_accel, sensor_gyro and sensor_baro with their temperatures), or an
// ArduPilot DataFlash log (IMU with T, BARO, PARM; the IMU readings as the firmware corrects
// them: its INS_ACC*/INS_GYR* calibration and, optionally, an INS_TCAL1 correction it applied).

#include <optional>
#include <string>

#include "imucal/thermal.hpp"
#include "warmup.hpp"

namespace imucal::sim {

/// The ArduPilot firmware's state while logging.
struct ArduPilotWarmupState {
  Vec3 accel_offs = Vec3(0.12, -0.08, 0.21), accel_scal = Vec3(1.004, 0.997, 1.009);  ///< INS_ACCOFFS_*, INS_ACCSCAL_*
  Vec3 gyro_offs = Vec3(0.004, -0.006, 0.002);                                       ///< INS_GYROFFS_*
  double accel_cal_temp_degc = 25, gyro_cal_temp_degc = 12;                          ///< INS_ACC1_CALTEMP, INS_GYR1_CALTEMP
  std::optional<ArduPilotTcal> tcal;  ///< INS_TCAL1_* applied by the firmware (ENABLE = 1)
};

std::string warmup_ulog(const WarmupRecording& w);
std::string warmup_dataflash(const WarmupRecording& w, const ArduPilotWarmupState& fw);

/// An old, different INS_TCAL1 calibration (for a log whose correction must be undone).
ArduPilotTcal example_active_tcal(const WarmupRecording& w);

/// The truth as JSON: polynomials about tref (constant first), units, what the gyro's constant holds.
std::string warmup_truth_json(const WarmupRecording& w);

}  // namespace imucal::sim
