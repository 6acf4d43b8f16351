#include "flight_log.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>
#include <fmt/format.h>

#include "imucal/flight_mag.hpp"
#include "imucal/gps_time.hpp"
#include "log_bytes.hpp"

namespace imucal::sim {

namespace {

std::int16_t mgauss(double gauss) { return static_cast<std::int16_t>(std::lround(gauss * 1000.0)); }
std::int16_t centi(double deg) { return static_cast<std::int16_t>(std::lround(deg * 100.0)); }

struct AttMsg {
  const char* name;
  std::uint8_t type, len;
  const char* format;
  const char* cols;
};
// ATT in float degrees; AHR2 and the EKF's Euler angles in centidegrees (their 'c'/'C' types);
// the EKF's quaternion as floats; the EKF messages with the core column C.
constexpr AttMsg kAttMsgs[] = {
    {"ATT", 70, 35, "Qffffff", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw"},
    {"AHR2", 74, 17, "QccC", "TimeUS,Roll,Pitch,Yaw"},
    {"XKF1", 75, 18, "QBccC", "TimeUS,C,Roll,Pitch,Yaw"},
    {"NKF1", 76, 18, "QBccC", "TimeUS,C,Roll,Pitch,Yaw"},
    {"XKQ", 77, 28, "QBffff", "TimeUS,C,Q1,Q2,Q3,Q4"},
    {"NKQ", 78, 28, "QBffff", "TimeUS,C,Q1,Q2,Q3,Q4"},
};

const AttMsg* att_msg(const std::string& name) {
  for (const AttMsg& m : kAttMsgs)
    if (name == m.name) return &m;
  return nullptr;
}

// One attitude message at t; core 1 of the EKF messages is written too, 2 ms later and 30° off
// in yaw (the reader must take core 0: interleaved, the two would make one jagged track).
void put_attitude(DataflashOut& d, const AttMsg& m, std::uint64_t t_us, double roll, double pitch, double yaw) {
  const std::string n = m.name;
  for (int core = 0; core < (n == "ATT" || n == "AHR2" ? 1 : 2); ++core) {
    const double y = std::fmod(yaw + 30.0 * core + 720.0, 360.0);
    std::string p;
    put<std::uint64_t>(p, t_us + 2000u * static_cast<std::uint64_t>(core));
    if (n != "ATT" && n != "AHR2") put<std::uint8_t>(p, static_cast<std::uint8_t>(core));
    if (n == "ATT") {
      put<float>(p, 0), put(p, static_cast<float>(roll)), put<float>(p, 0), put(p, static_cast<float>(pitch));
      put<float>(p, 0), put(p, static_cast<float>(y));
    } else if (n.find('Q') != std::string::npos) {
      const Eigen::Quaterniond q = attitude_from_euler_deg(roll, pitch, y);
      put(p, static_cast<float>(q.w())), put(p, static_cast<float>(q.x())), put(p, static_cast<float>(q.y())), put(p, static_cast<float>(q.z()));
    } else {
      put(p, centi(roll)), put(p, centi(pitch)), put(p, static_cast<std::uint16_t>(std::lround(y * 100.0)));
    }
    d.msg(m.type, p);
  }
}

// RCOU: the motors (1-4) differ about the throttle (yaw and roll control), mean the throttle.
constexpr double kMotPwmMin = 1100, kMotPwmMax = 1900;
std::uint16_t rcou_pwm(int ch, double throttle) {
  const double spread[4] = {0.03, -0.03, 0.02, -0.02};
  if (ch == 13) return 1500;
  if (ch > 4) return 0;
  return static_cast<std::uint16_t>(std::lround(kMotPwmMin + (kMotPwmMax - kMotPwmMin) * (throttle + spread[ch - 1])));
}

}  // namespace

std::string flight_dataflash(const FlightRecording& r, const FlightPlace& place) {
  DataflashOut d;
  d.fmt(64, 31, "PARM", "QNf", "TimeUS,Name,Value");
  d.fmt(65, 75, "MSG", "QZ", "TimeUS,Message");
  std::vector<const AttMsg*> att;
  for (const std::string& name : r.attitude_messages)
    if (const AttMsg* m = att_msg(name)) att.push_back(m), d.fmt(m->type, m->len, m->name, m->format, m->cols);
  const bool rcou = r.throttle_log == "RCOU";
  if (rcou) d.fmt(80, 39, "RCOU", "QHHHHHHHHHHHHHH", "TimeUS,C1,C2,C3,C4,C5,C6,C7,C8,C9,C10,C11,C12,C13,C14");
  else d.fmt(79, 23, "CTUN", "Qfff", "TimeUS,ThI,ABst,ThO");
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
  if (rcou) {  // a quad on outputs 1-4, a servo on 13 (not a motor), over MOT_PWM_MIN..MAX
    for (int ch = 1; ch <= 4; ++ch) param("SERVO" + std::to_string(ch) + "_FUNCTION", 32 + ch);
    param("SERVO13_FUNCTION", 1);
    param("MOT_PWM_MIN", kMotPwmMin), param("MOT_PWM_MAX", kMotPwmMax);
  }
  param("COMPASS_DEV_ID", r.mag_device_id ? static_cast<double>(r.mag_device_id) : 97539.0);
  static constexpr double kDevIds[] = {97539, 263178, 590114, 658953};
  for (std::size_t c = 0; c < r.more.size() && c + 1 < std::size(kDevIds); ++c) {
    const std::string n = std::to_string(c + 2);
    param("COMPASS_OFS" + n + "_X", 0), param("COMPASS_OFS" + n + "_Y", 0), param("COMPASS_OFS" + n + "_Z", 0);
    param("COMPASS_DEV_ID" + n, kDevIds[c + 1]);
    param("COMPASS_ORIENT" + n, 0);  // as the installer left it: the rotation the sim mounted it with is the truth
  }
  // Time order across messages, as the autopilot writes them: merge by time.
  std::size_t ia = 0, ib = 0, im = 0, it = 0;
  std::int64_t next_gps_us = 0;
  const double gps_s = static_cast<double>(place.utc_us) * 1e-6 - 315964800.0 + gps_minus_utc_s(place.utc_us);
  while (im < r.mag.size()) {
    const std::int64_t ta = ia < r.attitude.size() ? r.attitude[ia].t_us : INT64_MAX, tb = ib < r.current.size() ? r.current[ib].t_us : INT64_MAX;
    const std::int64_t tt = it < r.throttle.size() ? r.throttle[it].t_us : INT64_MAX;
    const std::int64_t tm = r.mag[im].t_us, t = std::min({ta, tb, tm, tt});
    std::string p;
    put<std::uint64_t>(p, static_cast<std::uint64_t>(t));
    if (t == ta) {
      for (std::size_t k = 0; k < att.size(); ++k)
        put_attitude(d, *att[k], static_cast<std::uint64_t>(t), r.roll_deg[ia], r.pitch_deg[ia], r.yaw_deg[ia] + (k == 0 ? 0.0 : r.wrong_yaw_deg));
      ++ia;
    } else if (t == tt && rcou) {
      for (int ch = 1; ch <= 14; ++ch) put(p, rcou_pwm(ch, r.throttle[it].throttle));
      d.msg(80, p);
      ++it;
    } else if (t == tt) {
      put<float>(p, 0), put<float>(p, 0), put(p, static_cast<float>(r.throttle[it].throttle));
      d.msg(79, p);
      ++it;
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

std::string flight_ulog(const FlightRecording& r, const FlightPlace& place) {
  UlogOut u;
  const std::uint32_t mag_id = r.mag_device_id ? r.mag_device_id : 396809;  // default: an IST8310 on I2C bus 3
  u.key_value('I', "char[3] sys_name", "PX4");
  {  // 0xMMmmpptt; from 1.12 sensor_mag is raw, calibrated in the sensors module
    std::string v;
    put<std::uint32_t>(v, r.px4_version);
    u.key_value('I', "uint32_t ver_sw_release", v);
  }
  u.param<std::int32_t>("int32_t", "CAL_MAG0_ID", static_cast<std::int32_t>(r.px4_slot_id ? r.px4_slot_id : mag_id));
  u.param<std::int32_t>("int32_t", "CAL_MAG0_ROT", r.px4_mag_rot_logged == -2 ? r.px4_mag_rot : r.px4_mag_rot_logged);
  u.param<std::int32_t>("int32_t", "SENS_BOARD_ROT", r.px4_board_rot);
  u.param<float>("float", "SENS_BOARD_X_OFF", static_cast<float>(r.px4_board_off_deg.x()));
  u.param<float>("float", "SENS_BOARD_Y_OFF", static_cast<float>(r.px4_board_off_deg.y()));
  u.param<float>("float", "SENS_BOARD_Z_OFF", static_cast<float>(r.px4_board_off_deg.z()));
  u.param<std::int32_t>("int32_t", "CAL_MAG_COMP_TYP", 0);
  const bool thr = r.current.empty();
  const bool outputs = thr && r.throttle_log == "actuator_outputs";
  if (outputs) {  // a quad on main outputs 1-4 over PWM_MAIN_MINn..MAXn, a servo on 5
    for (int i = 1; i <= 4; ++i) {
      u.param<std::int32_t>("int32_t", "PWM_MAIN_FUNC" + std::to_string(i), 100 + i);
      u.param<std::int32_t>("int32_t", "PWM_MAIN_MIN" + std::to_string(i), 1100);
      u.param<std::int32_t>("int32_t", "PWM_MAIN_MAX" + std::to_string(i), 1900);
    }
    u.param<std::int32_t>("int32_t", "PWM_MAIN_FUNC5", 201);
  }
  u.msg('F', "sensor_mag:uint64_t timestamp;uint64_t timestamp_sample;uint32_t device_id;float x;float y;float z;float temperature;"
             "uint32_t error_count");
  u.msg('F', "vehicle_attitude:uint64_t timestamp;uint64_t timestamp_sample;float[4] q");
  u.msg('F', outputs ? "actuator_outputs:uint64_t timestamp;uint32_t noutputs;float[16] output"
           : thr     ? "actuator_motors:uint64_t timestamp;uint64_t timestamp_sample;float[12] control"
                     : "battery_status:uint64_t timestamp;float voltage_v;float current_a");
  u.msg('F', "vehicle_gps_position:uint64_t timestamp;uint64_t time_utc_usec;int32_t lat;int32_t lon;int32_t alt;uint8_t fix_type");
  const char* topics[4] = {"sensor_mag", "vehicle_attitude", outputs ? "actuator_outputs" : thr ? "actuator_motors" : "battery_status",
                           "vehicle_gps_position"};
  for (std::uint16_t i = 0; i < 4; ++i) {
    std::string a(1, '\0');
    put(a, i);
    u.msg('A', a + topics[i]);
  }
  // Every data message with its time, then written in time order (as the logger does).
  std::vector<std::pair<std::int64_t, std::string>> out;
  auto data = [&](std::uint16_t id, std::int64_t t_us) {
    std::string d;
    put(d, id);
    put<std::uint64_t>(d, static_cast<std::uint64_t>(t_us));
    return d;
  };
  for (const Sample& m : r.mag) {
    std::string d = data(0, m.t_us);
    put<std::uint64_t>(d, static_cast<std::uint64_t>(m.t_us));
    put(d, mag_id);
    for (int a = 0; a < 3; ++a) put(d, static_cast<float>(m.value(a)));
    put<float>(d, 35.0f), put<std::uint32_t>(d, 0);
    out.emplace_back(m.t_us, std::move(d));
  }
  for (const AttitudeSample& a : r.attitude) {
    std::string d = data(1, a.t_us);
    put<std::uint64_t>(d, static_cast<std::uint64_t>(a.t_us));
    const Eigen::Quaterniond& q = a.body_to_ned;
    put(d, static_cast<float>(q.w())), put(d, static_cast<float>(q.x())), put(d, static_cast<float>(q.y())), put(d, static_cast<float>(q.z()));
    out.emplace_back(a.t_us, std::move(d));
  }
  if (outputs) {
    for (const ThrottleSample& t : r.throttle) {
      std::string d = data(2, t.t_us);
      put<std::uint32_t>(d, 5);
      const double spread[4] = {0.03, -0.03, 0.02, -0.02};
      for (int m = 0; m < 16; ++m) put(d, m < 4 ? static_cast<float>(1100 + 800 * (t.throttle + spread[m])) : m == 4 ? 1500.0f : 0.0f);
      out.emplace_back(t.t_us, std::move(d));
    }
  } else if (thr) {
    for (const ThrottleSample& t : r.throttle) {
      std::string d = data(2, t.t_us);
      put<std::uint64_t>(d, static_cast<std::uint64_t>(t.t_us));
      // A quad: the motors differ (yaw, roll control) about the mean throttle; the rest unused.
      const double spread[4] = {0.03, -0.03, 0.02, -0.02};
      for (int m = 0; m < 12; ++m) put(d, m < 4 ? static_cast<float>(t.throttle + spread[m]) : std::numeric_limits<float>::quiet_NaN());
      out.emplace_back(t.t_us, std::move(d));
    }
  } else {
    for (const CurrentSample& c : r.current) {
      std::string d = data(2, c.t_us);
      put<float>(d, 16.0f), put(d, static_cast<float>(c.current_a));
      out.emplace_back(c.t_us, std::move(d));
    }
  }
  const std::int64_t end_us = r.mag.empty() ? 0 : r.mag.back().t_us;
  for (std::int64_t t = 0; t <= end_us; t += 200000) {  // 5 Hz fixes
    std::string d = data(3, t);
    put<std::uint64_t>(d, static_cast<std::uint64_t>(place.utc_us + t));
    put(d, static_cast<std::int32_t>(std::lround(place.lat_deg * 1e7))), put(d, static_cast<std::int32_t>(std::lround(place.lon_deg * 1e7)));
    put(d, static_cast<std::int32_t>(std::lround(place.alt_m * 1e3)));
    put<std::uint8_t>(d, 3);
    out.emplace_back(t, std::move(d));
  }
  std::stable_sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& [t, d] : out) u.msg('D', d);
  return std::move(u.bytes());
}

std::string flight_truth_json(const FlightRecording& r) {
  const char* names[] = {"b_x", "b_y", "b_z", "s_xx", "s_yy", "s_zz", "s_xy", "s_xz", "s_yz", "k_x", "k_y", "k_z"};
  const std::vector<double> p = r.truth.params();
  const bool thr = r.current.empty();
  std::string s = fmt::format("{{\n  \"model\": \"calibrated = M(raw + b) + k*{}, M = I + S; b gauss, k {}\",\n  \"interference\": \"{}\",\n  \"params\": {{",
                              thr ? "throttle" : "current_a", thr ? "gauss per unit throttle" : "gauss/A", thr ? "throttle" : "current");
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
