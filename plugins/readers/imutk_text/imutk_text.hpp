#pragma once
/// @file imutk_text.hpp
/// Reader `imutk_text`: the imu_tk text format (no header; each line `t x y z`, whitespace
/// separated, t in s, x y z in the sensor's units or raw counts). One sensor per file:
/// ReaderOptions::sensor (default accel).
namespace imucal {
class Registry;
void register_imutk_text(Registry& registry);
}  // namespace imucal
