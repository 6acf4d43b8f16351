#include "flight_log.hpp"

#include <cmath>
#include <fmt/format.h>

#include "imucal/gps_time.hpp"
#include "log_bytes.hpp"

namespace imucal::sim {

namespace {

std::int16_t mgauss(double gauss) { return static_cast<std::int16_t>(std::lround(gauss * 1000.0)); }

}  // namespace

std::string flight_dataflash(const FlightRecording& r, const FlightPlace& place) {
  DataflashOut d;
  d.fmt(64, 31, "PARM", "QNf", "TimeUS,Name,Value");
  d.fmt(65, 75, "MSG", "QZ", "TimeUS,Message");
  d.fmt(70, 35, "ATT", "Qffffff", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw");
  d.fmt(71, 20, "BAT", "QBff", "TimeUS,Inst,Volt,Curr");
  d.fmt(72, 30, "MAG", "QBhhhhhhhhh", "TimeUS,I,MagX,MagY,MagZ,OfsX,OfsY,OfsZ,MOX,MOY,MOZ");
  d.fmt(73, 31, "GPS", "QBBIHLLf", "TimeUS,I,Status,GMS,GWk,Lat,Lng,Alt");
  std::string m;
  put<std::uint64_t>(m, 0);
  put_text(m, "ArduCopter V4.5.7 (2a3dc4b7)", 64);
  d.msg(65, m);
  auto param = [&](const std::string& name, double v) {
    std::string p;
    put<std::uint64_t>(p, 0);
    put_text(p, name, 16);
    put(p, static_cast<float>(v));
    d.msg(64, p);
  };
  param("COMPASS_OFS_X", 0), param("COMPASS_OFS_Y", 0), param("COMPASS_OFS_Z", 0);
  param("COMPASS_DEV_ID", 97539);
  // Time order across messages, as the autopilot writes them: merge by time.
  std::size_t ia = 0, ib = 0, im = 0;
  std::int64_t next_gps_us = 0;
  const double gps_s = static_cast<double>(place.utc_us) * 1e-6 - 315964800.0 + gps_minus_utc_s(place.utc_us);
  while (im < r.mag.size()) {
    const std::int64_t ta = ia < r.attitude.size() ? r.attitude[ia].t_us : INT64_MAX, tb = ib < r.current.size() ? r.current[ib].t_us : INT64_MAX;
    const std::int64_t tm = r.mag[im].t_us, t = std::min({ta, tb, tm});
    std::string p;
    put<std::uint64_t>(p, static_cast<std::uint64_t>(t));
    if (t == ta) {
      put<float>(p, 0), put(p, static_cast<float>(r.roll_deg[ia])), put<float>(p, 0), put(p, static_cast<float>(r.pitch_deg[ia]));
      put<float>(p, 0), put(p, static_cast<float>(r.yaw_deg[ia]));
      d.msg(70, p);
      ++ia;
    } else if (t == tb) {
      put<std::uint8_t>(p, 0), put<float>(p, 16.0f), put(p, static_cast<float>(r.current[ib].current_a));
      d.msg(71, p);
      ++ib;
    } else {
      put<std::uint8_t>(p, 0);
      for (int a = 0; a < 3; ++a) put(p, mgauss(r.mag[im].value(a)));
      for (int a = 0; a < 6; ++a) put<std::int16_t>(p, 0);
      d.msg(72, p);
      ++im;
    }
    if (t >= next_gps_us) {  // 5 Hz fixes
      const double g = gps_s + static_cast<double>(t) * 1e-6;
      const double week = std::floor(g / 604800.0);
      std::string q;
      put<std::uint64_t>(q, static_cast<std::uint64_t>(t));
      put<std::uint8_t>(q, 0), put<std::uint8_t>(q, 3);
      put(q, static_cast<std::uint32_t>(std::lround((g - week * 604800.0) * 1000.0)));
      put(q, static_cast<std::uint16_t>(week));
      put(q, static_cast<std::int32_t>(std::lround(place.lat_deg * 1e7))), put(q, static_cast<std::int32_t>(std::lround(place.lon_deg * 1e7)));
      put(q, static_cast<float>(place.alt_m));
      d.msg(73, q);
      next_gps_us = t + 200000;
    }
  }
  return std::move(d.bytes());
}

std::string flight_truth_json(const FlightRecording& r) {
  const char* names[] = {"b_x", "b_y", "b_z", "s_xx", "s_yy", "s_zz", "s_xy", "s_xz", "s_yz", "k_x", "k_y", "k_z"};
  const std::vector<double> p = r.truth.params();
  std::string s = "{\n  \"model\": \"calibrated = M(raw + b) + k*current_a, M = I + S; b gauss, k gauss/A\",\n  \"params\": {";
  for (std::size_t i = 0; i < p.size(); ++i) s += fmt::format("{}\"{}\": {:.9g}", i ? ", " : "", names[i], p[i]);
  return s + fmt::format("}},\n  \"lag_s\": {:.6f}\n}}\n", r.truth.lag_s);
}

}  // namespace imucal::sim
