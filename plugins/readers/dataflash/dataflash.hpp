#pragma once
/// @file dataflash.hpp
/// Reader `dataflash`: ArduPilot DataFlash .bin logs (ArduPilot's libraries/AP_Logger/LogStructure.h;
/// docs/readers.md), decoded from
/// their FMT messages with message ids resolved by name. Old (TimeMS, IMU2/MAG2 names) and new
/// (TimeUS, instance column) layouts; legacy scaled types; PARM (the first value of each
/// parameter is kept, changes are counted); IMU, ACC, GYR, MAG, GPS. IMU/ACC/GYR values are
/// calibrated by the firmware. MAG is the corrected field in whole milligauss: the reader
/// recovers raw values with each message's own offsets and motor terms and the COMPASS_DIA*/
/// ODI*/SCALE* parameters (raw = M⁻¹·(Mag − MO)/s − Ofs) and says so. Resynchronises on
/// corruption at the next A3 95 with a known id.
namespace imucal {
class Registry;
void register_dataflash(Registry& registry);
}  // namespace imucal
