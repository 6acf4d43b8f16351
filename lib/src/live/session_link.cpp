// The MAVLink side of a session: heartbeats, firmware detection, stream requests, link
// health, and turning IMU/GPS messages into samples (docs/live.md, step 2).

#include <cmath>
#include <fmt/format.h>
#include <cstring>

#include "imucal/plugin/mavlink_int16.hpp"
#include "live/session_impl.hpp"

namespace imucal {
namespace {

using mavlink::get;
constexpr double kG = 9.80665;

using plugin::untruncate;

}  // namespace

void Session::Impl::record(const std::vector<std::uint8_t>& frame_bytes) {
  const std::uint64_t t = static_cast<std::uint64_t>(now_us);
  for (int k = 7; k >= 0; --k) recording.push_back(static_cast<std::uint8_t>(t >> (8 * k)));
  recording.insert(recording.end(), frame_bytes.begin(), frame_bytes.end());
}

void Session::Impl::send(std::uint32_t msgid, const std::vector<std::uint8_t>& payload) {
  if (!opt.talk) return;
  auto f = sender.frame(msgid, payload);
  record(f);
  out.insert(out.end(), f.begin(), f.end());
}

void Session::Impl::request_streams() {
  if (vehicle_sys < 0) return;
  const auto ts = static_cast<std::uint8_t>(vehicle_sys), tc = static_cast<std::uint8_t>(vehicle_comp);
  auto interval = [&](float msg, double hz) {
    const float p[7] = {msg, static_cast<float>(1e6 / hz), 0, 0, 0, 0, 0};
    send(76, mavlink::command_long_payload(ts, tc, mavlink::kCmdSetMessageInterval, p));
  };
  // PX4: SCALED_IMU (accel calibrated, mag raw); ArduPilot: RAW_IMU (all calibrated).
  const bool ap = firmware == Firmware::kArduPilot;
  interval(ap ? 27.0f : 26.0f, opt.imu_rate_hz);
  interval(24.0f, opt.gps_rate_hz);
  if (ap) {
    // Copter streams nothing by default; REQUEST_DATA_STREAM is the fallback that always works.
    send(66, mavlink::request_data_stream_payload(ts, tc, 1, static_cast<std::uint16_t>(std::min(opt.imu_rate_hz, 50.0)), true));
    send(66, mavlink::request_data_stream_payload(ts, tc, 2, 2, true));
  }
  if (firmware_version.empty()) {
    const float p[7] = {148, 0, 0, 0, 0, 0, 0};
    send(76, mavlink::command_long_payload(ts, tc, mavlink::kCmdRequestMessage, p));
  }
  streams_requested_us = now_us;
  ++stream_requests;
}

void Session::Impl::handle_frame(const mavlink::Frame& f) {
  // Keep a copy of every frame for the recording (re-encoded: same content, valid CRC).
  std::vector<std::uint8_t> payload = f.payload;
  payload.resize(std::min<std::size_t>(payload.size(), f.len));
  record(mavlink::encode(f.version, f.seq, f.sysid, f.compid, f.msgid, payload));
  const auto& p = f.payload;
  if (f.msgid == 0) {
    const std::uint8_t type = p[4], ap = p[5];
    if (type == 6 || (ap != 3 && ap != 12)) return;  // ground stations, gimbals, ...
    if (vehicle_sys < 0 && (opt.target_sysid < 0 || opt.target_sysid == f.sysid)) {
      vehicle_sys = f.sysid;
      vehicle_comp = f.compid;
      if (f.version == 2) sender.set_version(2);  // answer in the vehicle's MAVLink version
      firmware = ap == 3 ? Firmware::kArduPilot : Firmware::kPx4;
      encoding = ap == 3 ? mavlink::ParamEncoding::kCCast : mavlink::ParamEncoding::kBytewise;
      event("vehicle " + std::to_string(f.sysid) + "/" + std::to_string(f.compid) + ": " +
            (ap == 3 ? "ArduPilot" : "PX4") + ", MAVLink " + std::to_string(f.version));
      if (opt.talk) {
        request_streams();
        send(21, mavlink::param_request_list_payload(static_cast<std::uint8_t>(vehicle_sys), static_cast<std::uint8_t>(vehicle_comp)));
        params_request_us = params_started_us = now_us;
        list_requests = 1;
      }
      if (phase == SessionPhase::kConnecting) phase = SessionPhase::kParameters;
    }
  }
  if (f.sysid != vehicle_sys || f.compid != vehicle_comp) return;
  // Link health: sequence gaps are frames lost on the way.
  if (last_seq >= 0) {
    const int gap = (f.seq - last_seq - 1 + 256) % 256;
    if (gap > 0 && gap < 128) lost_frames += static_cast<std::uint64_t>(gap);
  }
  last_seq = f.seq;
  if (f.version == 2 && sender.version() != 2) sender.set_version(2);
  mavlink_version = f.version;
  const char* nm = mavlink::message_info(f.msgid) ? mavlink::message_info(f.msgid)->name : "?";
  ++rate_count[nm];
  switch (f.msgid) {
    case 22: handle_param_value(f); break;
    case 148: {
      const std::uint64_t caps = get<std::uint64_t>(p, 0);
      const std::uint32_t v = get<std::uint32_t>(p, 16);
      firmware_version = fmt::format("{}.{}.{}", (v >> 24) & 0xFF, (v >> 16) & 0xFF, (v >> 8) & 0xFF);
      if (caps & 131072) encoding = mavlink::ParamEncoding::kCCast;
      else if (caps & 16) encoding = mavlink::ParamEncoding::kBytewise;
      break;
    }
    case 253: {
      char t[51] = {};
      std::memcpy(t, p.data() + 1, 50);
      if (p[0] <= 4) event(std::string("vehicle says: ") + t);
      break;
    }
    case 77: {
      const std::uint16_t cmd = get<std::uint16_t>(p, 0);
      if (cmd == mavlink::kCmdSetMessageInterval && p[2] != 0 && p[2] != 5)
        event("vehicle refused SET_MESSAGE_INTERVAL (result " + std::to_string(p[2]) + ")");
      break;
    }
    case 24: {
      GeoFix g{now_us, get<std::int32_t>(p, 8) * 1e-7, get<std::int32_t>(p, 12) * 1e-7, get<std::int32_t>(p, 16) * 1e-3, p[28],
               "GPS_RAW_INT"};
      on_fix(g);
      break;
    }
    case 26: case 27: {
      const bool ap = firmware == Firmware::kArduPilot;
      // The message that carries usable data per firmware (docs/live.md, step 2).
      if ((ap && f.msgid != 27) || (!ap && f.msgid != 26)) break;
      const bool raw_imu = f.msgid == 27;
      const std::int64_t t = raw_imu ? static_cast<std::int64_t>(get<std::uint64_t>(p, 0))
                                     : static_cast<std::int64_t>(get<std::uint32_t>(p, 0)) * 1000;
      const std::size_t o = raw_imu ? 8 : 4;
      Vec3 a, g, m;
      for (int k = 0; k < 3; ++k) {
        a(k) = untruncate(get<std::int16_t>(p, o + 2 * static_cast<std::size_t>(k))) * 1e-3 * kG;
        g(k) = untruncate(get<std::int16_t>(p, o + 6 + 2 * static_cast<std::size_t>(k))) * 1e-3;
        m(k) = untruncate(get<std::int16_t>(p, o + 12 + 2 * static_cast<std::size_t>(k))) * 1e-3;
      }
      const std::string src = raw_imu ? "RAW_IMU" : "SCALED_IMU";
      on_sample(SensorKind::kAccel, t, a, src, true);
      on_sample(SensorKind::kGyro, t, g, src, true);
      on_sample(SensorKind::kMag, t, m, src, ap);  // PX4's SCALED_IMU mag is the driver's raw
      break;
    }
    default: break;
  }
}

void Session::Impl::link_timers() {
  if (opt.talk && now_us - last_heartbeat_sent_us >= 1000000) {
    // PX4 ≤ 1.14 stays silent on USB until it hears a heartbeat; keep sending at 1 Hz.
    send(0, mavlink::heartbeat_payload(6, 8, 0, 0, 4));
    last_heartbeat_sent_us = now_us;
  }
  // Measured message rates over ~1 s windows.
  if (rate_window_us < 0) rate_window_us = now_us;
  if (now_us - rate_window_us >= 1000000) {
    const double dt = static_cast<double>(now_us - rate_window_us) * 1e-6;
    rates_hz.clear();
    for (auto& [k, n] : rate_count) rates_hz[k] = static_cast<double>(n) / dt;
    rate_count.clear();
    rate_window_us = now_us;
  }
  const bool up = last_frame_us >= 0 && now_us - last_frame_us < static_cast<std::int64_t>(opt.link_timeout_s * 1e6) && !host_link_down;
  if (link_up && !up) {
    event(host_link_down ? "link lost: " + status : "no data for " + std::to_string(static_cast<int>(opt.link_timeout_s)) +
                                                        " s: collection paused (check the cable; the board may be rebooting)");
    streams_requested_us = -1;  // ask again when it comes back
  }
  if (!link_up && up && vehicle_sys >= 0 && streams_requested_us < 0 && opt.talk) {
    event("link back: requesting streams again");
    stream_requests = 0;
    request_streams();
  }
  link_up = up;
  // A stream that does not appear is asked for again (the request or the ACK may be lost).
  if (opt.talk && link_up && vehicle_sys >= 0 && streams_requested_us >= 0 && stream_requests < 6 &&
      now_us - streams_requested_us > 2500000) {
    const char* want = firmware == Firmware::kArduPilot ? "RAW_IMU" : "SCALED_IMU";
    if (rates_hz[want] < 0.5 * opt.imu_rate_hz) request_streams();
    else stream_requests = 0;  // healthy: a later reboot gets a fresh set of retries
  }
}

}  // namespace imucal
