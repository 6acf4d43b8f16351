#pragma once
// The numbers of one DataFlash message that need only its bytes and its FMT (no parameters, no
// stream state): time, instance, readings, the attitude's quaternion, a fix's UTC time. Pure, so
// a batch of messages can be decoded on another thread while the reader emits the previous one
// in order; what depends on the log so far (PARM, the MAG correction's undo, RCOU) stays with
// the reader.

#include <array>
#include <cstdint>

#include "plugins/readers/dataflash/dataflash_format.hpp"

namespace imucal::dataflash {

struct Decoded {
  std::int64_t t_us = 0;
  std::int64_t utc_us = 0;      // GPS
  int inst = 0;                 // I column or the digit of IMU2/MAG3; GPS: fix type
  bool out = false;             // there is something to emit (flight, GPS)
  std::array<double, 10> v{};   // IMU: acc, gyr, temp; MAG: mag, ofs, mo; attitude: w x y z; GPS: lat lon alt
};

/// Message time: TimeUS, else TimeMS × 1000, else 0.
std::int64_t time_us(const Format& f, const std::uint8_t* payload);

/// Decodes the families decode() handles (IMU, BARO, ACC/GYR, MAG, GPS, the flight family but
/// RCOU); others are left to the reader.
void decode(const Format& f, const std::uint8_t* payload, Decoded* out);

/// True for the families decode() handles.
inline bool decoded_off_thread(const Format& f) {
  switch (f.family) {
    case Family::kImu: case Family::kBaro: case Family::kAccGyr: case Family::kMag: case Family::kGps: return true;
    case Family::kFlight: return f.flight != Flight::kRcou;
    default: return false;
  }
}

}  // namespace imucal::dataflash
