#pragma once
/// @file ulog.hpp
/// Reader `ulog`: PX4 ULog (PX4's "ULog File Format",
/// https://docs.px4.io/main/en/dev_log/ulog_file_format.html). Header versions 0 and 1; flag bits
/// (unknown incompat bits refused; appended data followed, restarting at each offset);
/// formats with nested types and arrays; trailing padding not written; multi-instance topics
/// keyed by (topic, multi_id) with their device_id; dropouts reported; parameters at start
/// and changes; info messages. Streams: sensor_accel, sensor_gyro, sensor_mag (raw in current
/// PX4, calibrated in 2017-era logs whose formats carry x_raw), the calibrated sensor_combined
/// and vehicle_magnetometer, and vehicle_gps_position / sensor_gps fixes.
namespace imucal {
class Registry;
void register_ulog(Registry& registry);
/// Readers created after this call decode sensor_* messages of PX4's usual layout with direct
/// loads (on, the default) or field by field through the general path (off), for tests that
/// compare the two.
void set_ulog_packed_decode_for_tests(bool on);
}  // namespace imucal
