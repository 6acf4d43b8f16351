#pragma once
/// @file tlog.hpp
/// Reader `tlog`: MAVLink telemetry logs (QGroundControl, MAVProxy): records of an 8-byte
/// big-endian µs timestamp and one MAVLink 1 or 2 frame. Frames with a bad CRC are skipped,
/// counted and reported; parsing resumes at the next start byte. IMU streams: RAW_IMU,
/// SCALED_IMU/2/3, HIGHRES_IMU (per system/component, calibrated as the firmware streams
/// them: ArduPilot's are corrected, PX4's SCALED_IMU mag is raw); an all-zero accel/gyro in
/// SCALED_IMU2 (ArduSub) is not taken for an IMU. GPS_RAW_INT and GLOBAL_POSITION_INT give
/// fixes, PARAM_VALUE parameters, HEARTBEAT the firmware.
namespace imucal {
class Registry;
void register_tlog(Registry& registry);
}  // namespace imucal
