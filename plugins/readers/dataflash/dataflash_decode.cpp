// A message's numbers from its bytes and FMT alone (see dataflash_decode.hpp).

#include "plugins/readers/dataflash/dataflash_decode.hpp"

#include <algorithm>
#include <cmath>

#include "imucal/flight_mag.hpp"
#include "imucal/gps_time.hpp"
#include "imucal/plugin/numeric.hpp"

namespace imucal::dataflash {
namespace {

// Instance: the I column, else the digit in IMU2/MAG3.
int instance(const Format& f, const std::uint8_t* p) {
  return f.r.inst.present() ? plugin::saturate<int>(value(f.r.inst, p)) : f.name_instance;
}

void put3(const std::array<Field, 3>& c, const std::uint8_t* p, double* out) {
  for (int k = 0; k < 3; ++k) out[k] = value(c[static_cast<std::size_t>(k)], p);
}

void put_quaternion(const Eigen::Quaterniond& q, Decoded* d) {
  for (int k = 0; k < 4; ++k) d->v[static_cast<std::size_t>(k)] = q.coeffs()[k];  // x y z w
}

// ATT and the EKF's messages, core 0 only; BAT/CURR first battery only; CTUN throttle.
void flight(const Format& f, const std::uint8_t* p, Decoded* d) {
  const Roles& r = f.r;
  d->t_us = time_us(f, p);
  if (r.core.present() && value(r.core, p) != 0) return;  // another EKF core
  switch (f.flight) {
    case Flight::kEuler: {
      const double roll = value(r.roll, p), pitch = value(r.pitch, p), yaw = value(r.yaw, p);
      if (!(std::isfinite(roll) && std::isfinite(pitch) && std::isfinite(yaw))) return;
      put_quaternion(attitude_from_euler_deg(roll, pitch, yaw), d);
      d->out = true;
      return;
    }
    case Flight::kQuaternion: {
      const Eigen::Quaterniond q(value(r.q[0], p), value(r.q[1], p), value(r.q[2], p), value(r.q[3], p));
      if (!(q.coeffs().allFinite() && q.norm() > 0.5)) return;
      put_quaternion(q.normalized(), d);
      d->out = true;
      return;
    }
    case Flight::kCtun: {
      if (!r.throttle.present()) return;
      const double thr = value(r.throttle, p) * (r.throttle.type == 'f' ? 1.0 : 0.001);
      if (!std::isfinite(thr)) return;
      d->v[0] = std::clamp(thr, 0.0, 1.0);
      d->out = true;
      return;
    }
    case Flight::kCurrent: {
      if (!r.curr.present() || (r.battery.present() && value(r.battery, p) != 0)) return;
      const char type = r.curr.type;
      const bool centi = type == 'h' || type == 'H' || type == 'i' || type == 'I';
      const double a = value(r.curr, p) * (centi ? 0.01 : 1.0);
      if (!std::isfinite(a)) return;
      d->v[0] = a;
      d->out = true;
      return;
    }
    case Flight::kRcou: case Flight::kNone: return;
  }
}

void gps(const Format& f, const std::uint8_t* p, Decoded* d) {
  const Roles& r = f.r;
  d->t_us = time_us(f, p);
  // GPS time: GWk/GMS (Copter 3.3 on), or Week/TimeMS with the boot time in T (about 2015).
  const bool old_week = !r.gwk.present() && r.week.present();
  if (old_week && r.boot_ms.present()) d->t_us = plugin::saturate<std::int64_t>(value(r.boot_ms, p) * 1000);
  d->utc_us = old_week ? utc_us_from_gps(value(r.week, p), value(r.time_ms_gps, p)) : utc_us_from_gps(value(r.gwk, p), value(r.gms, p));
  const double lat = value(r.lat, p), lon = value(r.lng, p);
  d->v[0] = lat, d->v[1] = lon, d->v[2] = value(r.alt, p);
  d->inst = r.status.present() ? plugin::saturate<int>(value(r.status, p)) : 0;
  d->out = std::isfinite(lat) && std::isfinite(lon) && (lat != 0 || lon != 0);
}

}  // namespace

std::int64_t time_us(const Format& f, const std::uint8_t* p) {
  if (f.r.time_us.present()) return plugin::saturate<std::int64_t>(value(f.r.time_us, p));
  return f.r.time_ms.present() ? plugin::saturate<std::int64_t>(value(f.r.time_ms, p) * 1000) : 0;
}

void decode(const Format& f, const std::uint8_t* p, const MagUndos& undo, Decoded* d, std::atomic<bool>* wanted) {
  const Roles& r = f.r;
  d->out = false;
  switch (f.family) {
    case Family::kImu:
      d->inst = instance(f, p);
      d->t_us = time_us(f, p);
      if (r.v1[0].present()) put3(r.v1, p, &d->v[0]), d->v[6] = value(r.temp, p);
      if (r.v2[0].present()) put3(r.v2, p, &d->v[3]);
      return;
    case Family::kBaro:
      d->t_us = time_us(f, p);
      d->inst = instance(f, p);
      d->v[0] = value(r.press, p), d->v[1] = value(r.temp, p);
      return;
    case Family::kAccGyr:
      d->t_us = r.sample_us.present() ? plugin::saturate<std::int64_t>(value(r.sample_us, p)) : time_us(f, p);
      d->inst = instance(f, p);
      put3(r.v1, p, &d->v[0]);
      return;
    case Family::kMag: {
      d->inst = instance(f, p);
      d->t_us = time_us(f, p);
      put3(r.v1, p, &d->v[0]);
      put3(r.v2, p, &d->v[3]);
      put3(r.v3, p, &d->v[6]);
      if (!(std::isfinite(d->v[6]) && std::isfinite(d->v[7]) && std::isfinite(d->v[8]))) put3(r.v4, p, &d->v[6]);
      if (d->inst < 0 || d->inst >= kUndoInstances) return;
      const MagUndo* u = undo[static_cast<std::size_t>(d->inst)];
      if (u == nullptr) {
        wanted[d->inst].store(true, std::memory_order_relaxed);
        return;
      }
      const Vec3 raw = mag_raw_gauss(*u, Vec3(d->v[0], d->v[1], d->v[2]), Vec3(d->v[3], d->v[4], d->v[5]), Vec3(d->v[6], d->v[7], d->v[8]));
      d->v[0] = raw.x(), d->v[1] = raw.y(), d->v[2] = raw.z();
      d->out = true;
      return;
    }
    case Family::kFlight: return flight(f, p, d);
    case Family::kGps: return gps(f, p, d);
    default: return;
  }
}

}  // namespace imucal::dataflash
