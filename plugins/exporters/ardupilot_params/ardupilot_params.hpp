#pragma once
/// @file ardupilot_params.hpp
/// Exporter `ardupilot`: a Mission Planner / MAVProxy-loadable .param file (`NAME,VALUE`) with
/// INS_ACC*OFFS_*, INS_ACC*SCAL_*, COMPASS_OFS*_*, COMPASS_DIA*_*, COMPASS_ODI*_*, COMPASS_SCALE*
/// in ArduPilot's convention: accel offset subtracted; compass offset added, milligauss,
/// m = M·(s·(raw + OFS)) with M symmetric (DIA, ODI) and s = COMPASS_SCALE. The frame is the
/// frame of the input data (ArduPilot calibrates in its rotated body frame).
namespace imucal {
class Registry;
void register_ardupilot_params(Registry& registry);
}  // namespace imucal
