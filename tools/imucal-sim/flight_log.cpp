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
  static constexpr double kDevIds[] = {97539, 263178, 590114, 658953};
  for (std::size_t c = 0; c < r.more.size() && c + 1 < std::size(kDevIds); ++c) {
    const std::string n = std::to_string(c + 2);
    param("COMPASS_OFS" + n + "_X", 0), param("COMPASS_OFS" + n + "_Y", 0), param("COMPASS_OFS" + n + "_Z", 0);
    param("COMPASS_DEV_ID" + n, kDevIds[c + 1]);
    param("COMPASS_ORIENT" + n, 0);  // as the installer left it: the rotation the sim mounted it with is the truth
  }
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
      for (std::size_t c = 0; c < r.more.size(); ++c) {  // the other compasses at the same time, MAG instance c + 1
        std::string q;
        put<std::uint64_t>(q, static_cast<std::uint64_t>(t));
        put<std::uint8_t>(q, static_cast<std::uint8_t>(c + 1));
        for (int a = 0; a < 3; ++a) put(q, mgauss(r.more[c].mag[im].value(a)));
        for (int a = 0; a < 6; ++a) put<std::int16_t>(q, 0);
        d.msg(72, q);
      }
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
  s += fmt::format("}},\n  \"lag_s\": {:.6f}", r.truth.lag_s);
  // Every compass (the first again), with the rotation it is mounted with (ArduPilot id: what
  // COMPASS_ORIENTn should be), and the field the flight used.
  s += ",\n  \"compasses\": [";
  auto one = [&](const FlightTruth& t, int rotation_id, std::size_t k) {
    const std::vector<double> q = t.params();
    s += fmt::format("{}\n    {{\"instance\": {}, \"rotation_id\": {}, \"lag_s\": {:.6f}, \"params\": {{", k ? "," : "", k, rotation_id, t.lag_s);
    for (std::size_t i = 0; i < q.size(); ++i) s += fmt::format("{}\"{}\": {:.9g}", i ? ", " : "", names[i], q[i]);
    s += "}}";
  };
  one(r.truth, 0, 0);
  for (std::size_t c = 0; c < r.more.size(); ++c) one(r.more[c].truth, r.more[c].rotation_id, c + 1);
  s += fmt::format("\n  ],\n  \"field_ned_gauss\": [{:.9g}, {:.9g}, {:.9g}]\n}}\n", r.field_ned_gauss.x(), r.field_ned_gauss.y(),
                   r.field_ned_gauss.z());
  return s;
}

}  // namespace imucal::sim
