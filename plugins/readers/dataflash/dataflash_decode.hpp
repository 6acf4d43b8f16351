#pragma once
// The numbers of one DataFlash message that need only its bytes and its FMT (no parameters, no
// stream state): time, instance, readings, the attitude's quaternion, a fix's UTC time. Pure, so
// a batch of messages can be decoded on another thread while the reader emits the previous one
// in order; what depends on the log so far (PARM, the MAG correction's undo, RCOU) stays with
// the reader.

#include <array>
#include <atomic>
#include <cstdint>

#include "imucal/types.hpp"

#include "plugins/readers/dataflash/dataflash_format.hpp"

namespace imucal::dataflash {

/// What undoes a compass's onboard correction: raw = m_inv·(m − MO)/scale − Ofs.
struct MagUndo {
  Mat3 m_inv = Mat3::Identity();
  double scale = 1;
};
/// The undo of compass instances 0..kUndoInstances-1 as the parameters stand (null: not known
/// yet, the reader applies it when it emits).
constexpr int kUndoInstances = 8;
using MagUndos = std::array<const MagUndo*, kUndoInstances>;

/// The raw field in gauss from the logged (corrected, mGauss) one, its offsets and motor terms.
inline Vec3 mag_raw_gauss(const MagUndo& u, const Vec3& m, const Vec3& ofs, const Vec3& mo) {
  const Vec3 raw_mG = u.m_inv * (m - (mo.allFinite() ? mo : Vec3::Zero())) / u.scale - (ofs.allFinite() ? ofs : Vec3::Zero());
  return raw_mG / 1000.0;
}

struct Decoded {
  std::int64_t t_us = 0;
  std::int64_t utc_us = 0;      // GPS
  int inst = 0;                 // I column or the digit of IMU2/MAG3; GPS: fix type
  bool out = false;             // there is something to emit (flight, GPS); MAG: v holds the raw field
  std::array<double, 10> v{};   // IMU: acc, gyr, temp; MAG: mag, ofs, mo (or raw); attitude: x y z w; GPS: lat lon alt
};

/// Message time: TimeUS, else TimeMS × 1000, else 0.
std::int64_t time_us(const Format& f, const std::uint8_t* payload);

/// Decodes the families decode() handles (IMU, BARO, ACC/GYR, MAG, GPS, the flight family but
/// RCOU); others are left to the reader. A MAG whose instance has no undo yet sets *wanted.
void decode(const Format& f, const std::uint8_t* payload, const MagUndos& undo, Decoded* out, std::atomic<bool>* wanted);

/// True for the families decode() handles.
inline bool decoded_off_thread(const Format& f) {
  switch (f.family) {
    case Family::kImu: case Family::kBaro: case Family::kAccGyr: case Family::kMag: case Family::kGps: return true;
    case Family::kFlight: return f.flight != Flight::kRcou;
    default: return false;
  }
}

}  // namespace imucal::dataflash
