#include "plugins/readers/tlog/tlog.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <cstring>
#include <map>
#include <optional>
#include <set>
#include <string>

#include "imucal/plugin/device_clock.hpp"
#include "imucal/plugin/mavlink_int16.hpp"
#include "imucal/plugin/stream_checks.hpp"
#include "imucal/plugin/stream_ids.hpp"
#include "imucal/mavlink.hpp"
#include "imucal/registry.hpp"

namespace imucal {
namespace {

constexpr double kG = 9.80665;
using mavlink::get;

class TlogReader final : public Reader {
 public:
  TlogReader(SampleSink& sink, const ReaderOptions& o) : checks_(sink), sink_(checks_), opt_(o) {}

  void feed(std::span<const std::byte> bytes) override {
    // 1 MiB slices: memory stays flat however large the file.
    const auto* p = reinterpret_cast<const std::uint8_t*>(bytes.data());
    constexpr std::size_t kSlice = 1 << 20;
    for (std::size_t i = 0; i < bytes.size(); i += kSlice) {
      const std::size_t k = std::min(kSlice, bytes.size() - i);
      buf_.insert(buf_.end(), p + i, p + i + k);
      consume(false);
    }
  }
  void finish() override {
    consume(true);
    fw_said_ = true;
    flush();
    if (bad_crc_ > 0)
      sink_.on_error(std::to_string(bad_crc_) + " frames with a bad CRC skipped (first at byte " + std::to_string(first_bad_) + ")", true);
    if (!buf_.empty() && buf_.size() > 0)
      sink_.on_error("byte " + std::to_string(offset_) + ": truncated last record (" + std::to_string(buf_.size()) + " bytes) dropped", true);
    if (filtered_ > 0)
      sink_.on_error(std::to_string(filtered_) + " frames from other systems/components ignored (--sysid/--compid)", true);
    if (frames_ == 0) sink_.on_error("no valid MAVLink frame found", false);
    for (const auto& [key, id] : stream_msg_) {
      // What the vehicle said it streams this message at.
      auto it = intervals_us_.find(std::make_pair(std::get<0>(key), std::get<1>(key)));
      if (it != intervals_us_.end() && it->second > 0)
        checks_.claim_rate(id, 1e6 / it->second, fmt_interval(std::get<1>(key)));
    }
    checks_.finish();
  }

 private:
  // Length of a complete, CRC-valid frame at b[0..n), 0 if invalid, -1 if more bytes are needed.
  long frame_at(const std::uint8_t* b, std::size_t n, mavlink::Frame* f) {
    if (n < 1) return -1;
    if (b[0] != 0xFE && b[0] != 0xFD) return 0;
    const bool v2 = b[0] == 0xFD;
    const std::size_t hdr = v2 ? 10 : 6;
    if (n < hdr) return -1;
    const std::uint8_t len = b[1];
    const bool sig = v2 && (b[2] & 1);
    const std::size_t total = hdr + len + 2 + (sig ? 13 : 0);
    if (n < total) return -1;
    if (v2 && (b[2] & ~1)) return 0;
    const std::uint32_t id = v2 ? (b[7] | (b[8] << 8) | (static_cast<std::uint32_t>(b[9]) << 16)) : b[5];
    const mavlink::MessageInfo* info = mavlink::message_info(id);
    f->msgid = id;
    f->version = v2 ? 2 : 1;
    f->sysid = b[v2 ? 5 : 3];
    f->compid = b[v2 ? 6 : 4];
    f->len = len;
    if (info == nullptr) {
      f->payload.clear();
      return static_cast<long>(total);  // a message imucal does not decode: skip by length
    }
    std::uint16_t c = mavlink::crc(std::span<const std::uint8_t>(b + 1, hdr - 1 + len));
    c = mavlink::crc_accumulate(info->crc_extra, c);
    if (c != static_cast<std::uint16_t>(b[hdr + len] | (b[hdr + len + 1] << 8))) return 0;
    f->payload.assign(b + hdr, b + hdr + len);
    if (f->payload.size() < info->len_v2) f->payload.resize(info->len_v2, 0);
    return static_cast<long>(total);
  }

  void consume(bool at_end) {
    std::size_t i = 0;
    mavlink::Frame f;
    while (buf_.size() - i >= 9) {
      const std::uint8_t* b = buf_.data() + i;
      const long n = frame_at(b + 8, buf_.size() - i - 8, &f);
      if (n < 0) {
        if (!at_end) break;
        // A frame cut by the end of the file: stop here, finish() reports the remainder.
        break;
      }
      if (n == 0) {
        // Bad CRC or not a frame: look for the next start byte and assume a timestamp before it.
        if (buf_[i + 8] == 0xFE || buf_[i + 8] == 0xFD) {
          if (bad_crc_++ == 0) first_bad_ = offset_ + i + 8;
        }
        std::size_t j = i + 9;
        while (j < buf_.size() && buf_[j] != 0xFE && buf_[j] != 0xFD) ++j;
        if (j >= buf_.size()) {
          i = buf_.size() > 8 ? buf_.size() - 8 : 0;
          break;
        }
        i = j >= 8 ? j - 8 : 0;
        continue;
      }
      std::uint64_t ts = 0;
      for (int k = 0; k < 8; ++k) ts = (ts << 8) | b[k];
      ++frames_;
      const bool wanted = (opt_.mavlink_sysid < 0 || f.sysid == opt_.mavlink_sysid) &&
                          (opt_.mavlink_compid < 0 || f.compid == opt_.mavlink_compid);
      if (!wanted) ++filtered_;
      if (!f.payload.empty() && wanted) {
        // Whether streamed IMU data is calibrated depends on the firmware: hold frames until
        // the vehicle's HEARTBEAT says which (or 2000 frames have passed).
        if (!fw_said_ && f.msgid != 0 && pending_.size() < 2000) {
          pending_.emplace_back(f, static_cast<std::int64_t>(ts));
          pending_at_.push_back(offset_ + i);
        } else {
          at(offset_ + i);
          handle(f, static_cast<std::int64_t>(ts));
          flush();
        }
      }
      i += 8 + static_cast<std::size_t>(n);
    }
    offset_ += i;
    buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(i));
  }

  // The vehicle's streams, keyed by (sysid, compid, message, kind).
  SensorId stream(std::uint8_t sys, std::uint8_t comp, std::uint32_t msgid, const std::string& msg, int src_inst,
                  SensorKind kind, bool calibrated) {
    const SensorId id = streams_.get(std::make_tuple(sys, comp, msg, static_cast<int>(kind)),
                                     StreamInfo{SensorId{kind, 0}, msg, src_inst, 0, calibrated}, sink_);
    stream_msg_.try_emplace(std::make_tuple(sys, msgid, static_cast<int>(kind), comp), id);
    return id;
  }
  static std::string fmt_interval(std::uint32_t msgid) {
    const mavlink::MessageInfo* m = mavlink::message_info(msgid);
    return std::string("MESSAGE_INTERVAL of ") + (m ? m->name : "?");
  }

  void emit(SensorId id, std::int64_t t, const Vec3& v) {
    Sample s;
    s.t_us = t;
    s.id = id;
    s.value = v;
    sink_.on_sample(s);
  }

  void at(std::uint64_t position) {
    position_ = position;
    checks_.at(position);
  }

  // A sample's time is the vehicle's own (time_boot_ms / time_usec, monotonic over reboots), as
  // in the live session: the record's timestamp is when the host received the frame, and a busy
  // host receives a burst of frames at one time. (A sender that leaves the field at 0 gets all
  // but its first reading dropped as repeating, and says so.)
  std::int64_t sample_time_us(const mavlink::Frame& f, std::int64_t device_us) {
    bool restarted = false;
    // One clock per message: a vehicle sends each message in time order, but not the messages in
    // order with each other (a backlog of one after another's newer frames).
    const std::int64_t t = clocks_[std::make_tuple(f.sysid, f.compid, f.msgid)].monotonic_us(device_us, &restarted);
    if (restarted) {
      const mavlink::MessageInfo* m = mavlink::message_info(f.msgid);
      sink_.on_error(fmt::format("byte {}: the clock of system {} component {} restarted (a reboot) in {}; its samples "
                                 "continue after the last ones before it", position_, f.sysid, f.compid, m ? m->name : "?"), true);
    }
    return t;
  }

  void handle(const mavlink::Frame& f, std::int64_t host_us) {
    const auto& p = f.payload;
    std::int64_t t_us = host_us;
    switch (f.msgid) {
      case 0: {  // HEARTBEAT: the autopilot's firmware (skip ground stations, type 6)
        const std::uint8_t type = p[4], ap = p[5];
        if (type == 6) ground_stations_.insert(f.sysid);
        if (type != 6 && !fw_said_) {
          if (ap == 3) sink_.on_info("firmware", "ardupilot"), fw_said_ = true, ardupilot_ = true;
          if (ap == 12) sink_.on_info("firmware", "px4"), fw_said_ = true;
        }
        break;
      }
      case 148: {  // AUTOPILOT_VERSION: flight_sw_version major.minor.patch (type in the low byte)
        const std::uint32_t v = get<std::uint32_t>(p, 16);
        sink_.on_info("version", fmt::format("{}.{}.{}", (v >> 24) & 0xFF, (v >> 16) & 0xFF, (v >> 8) & 0xFF));
        break;
      }
      case 22: {  // PARAM_VALUE
        char id[17] = {};
        std::memcpy(id, p.data() + 8, 16);
        sink_.on_param(id, static_cast<double>(get<float>(p, 0)));
        break;
      }
      case 244:  // MESSAGE_INTERVAL: interval_us int32 (-1 off, 0 default), message_id u16
        intervals_us_[std::make_pair(f.sysid, static_cast<std::uint32_t>(get<std::uint16_t>(p, 4)))] = get<std::int32_t>(p, 0);
        break;
      case 2: {  // SYSTEM_TIME: the vehicle's UTC (from its GPS; 0 until it has one)
        // A ground station sends its own (QGroundControl: system 255): not the vehicle's.
        if (f.sysid == 255 || ground_stations_.count(f.sysid)) break;
        const std::uint64_t unix_us = get<std::uint64_t>(p, 0);
        if (unix_us >= 946684800000000ull && unix_us < 4102444800000000ull) utc_us_ = static_cast<std::int64_t>(unix_us);
        break;
      }
      case 24: {  // GPS_RAW_INT
        GeoFix g{t_us, get<std::int32_t>(p, 8) * 1e-7, get<std::int32_t>(p, 12) * 1e-7, get<std::int32_t>(p, 16) * 1e-3,
                 p[28], "GPS_RAW_INT", utc_us_};
        sink_.on_fix(g);
        break;
      }
      case 33: {  // GLOBAL_POSITION_INT
        GeoFix g{t_us, get<std::int32_t>(p, 4) * 1e-7, get<std::int32_t>(p, 8) * 1e-7, get<std::int32_t>(p, 12) * 1e-3,
                 3, "GLOBAL_POSITION_INT", utc_us_};
        if (g.lat_deg != 0 || g.lon_deg != 0) sink_.on_fix(g);
        break;
      }
      case 26: case 27: case 116: case 129: {
        const bool raw = f.msgid == 27;
        const std::size_t o = raw ? 8 : 4;
        const char* name = f.msgid == 26 ? "SCALED_IMU" : f.msgid == 27 ? "RAW_IMU" : f.msgid == 116 ? "SCALED_IMU2" : "SCALED_IMU3";
        const int inst = f.msgid == 116 ? 1 : f.msgid == 129 ? 2 : 0;
        t_us = sample_time_us(f, raw ? static_cast<std::int64_t>(std::min<std::uint64_t>(get<std::uint64_t>(p, 0), plugin::DeviceClock::kMax_us))
                                     : static_cast<std::int64_t>(get<std::uint32_t>(p, 0)) * 1000);
        Vec3 a, g, m;
        for (int k = 0; k < 3; ++k) {
          // mG, mrad/s, mgauss, each the midpoint of the firmware's truncation interval
          a(k) = plugin::untruncate(get<std::int16_t>(p, o + 2 * k)) * 1e-3 * kG;
          g(k) = plugin::untruncate(get<std::int16_t>(p, o + 6 + 2 * k)) * 1e-3;
          m(k) = plugin::untruncate(get<std::int16_t>(p, o + 12 + 2 * k)) * 1e-3;
        }
        // ArduPilot corrects everything it streams; PX4's SCALED_IMU* mag is the driver's raw.
        const bool ag_cal = true, mag_cal = ardupilot_ || raw;
        // An all-zero accel and gyro (ArduSub's SCALED_IMU2) is not an IMU.
        if (!(a.isZero() && g.isZero())) {
          emit(stream(f.sysid, f.compid, f.msgid, name, inst, SensorKind::kAccel, ag_cal), t_us, a);
          emit(stream(f.sysid, f.compid, f.msgid, name, inst, SensorKind::kGyro, ag_cal), t_us, g);
        }
        emit(stream(f.sysid, f.compid, f.msgid, name, inst, SensorKind::kMag, mag_cal), t_us, m);
        break;
      }
      case 105: {  // HIGHRES_IMU: floats, SI, gauss; calibrated by both firmwares
        Vec3 a(get<float>(p, 8), get<float>(p, 12), get<float>(p, 16));
        Vec3 g(get<float>(p, 20), get<float>(p, 24), get<float>(p, 28));
        Vec3 m(get<float>(p, 32), get<float>(p, 36), get<float>(p, 40));
        const std::uint16_t upd = get<std::uint16_t>(p, 60);
        t_us = sample_time_us(f, static_cast<std::int64_t>(std::min<std::uint64_t>(get<std::uint64_t>(p, 0), plugin::DeviceClock::kMax_us)));
        if (upd & 0x7) emit(stream(f.sysid, f.compid, f.msgid, "HIGHRES_IMU", 0, SensorKind::kAccel, true), t_us, a);
        if (upd & 0x38) emit(stream(f.sysid, f.compid, f.msgid, "HIGHRES_IMU", 0, SensorKind::kGyro, true), t_us, g);
        if (upd & 0x1C0) emit(stream(f.sysid, f.compid, f.msgid, "HIGHRES_IMU", 0, SensorKind::kMag, true), t_us, m);
        break;
      }
      case 30: case 31: {  // ATTITUDE (roll, pitch, yaw, rad) / ATTITUDE_QUATERNION (q1..q4 = w, x, y, z): body to NED
        // The vehicle's: not a ground station's, and one (system, component) only (a gimbal's is not the vehicle's).
        if (f.sysid == 255 || ground_stations_.count(f.sysid)) break;
        const auto who = std::make_pair(f.sysid, f.compid);
        if (!attitude_from_) attitude_from_ = who;
        if (*attitude_from_ != who) break;
        Eigen::Quaterniond q;
        if (f.msgid == 30)
          q = Eigen::AngleAxisd(get<float>(p, 12), Vec3::UnitZ()) * Eigen::AngleAxisd(get<float>(p, 8), Vec3::UnitY()) *
              Eigen::AngleAxisd(get<float>(p, 4), Vec3::UnitX());
        else
          q = Eigen::Quaterniond(get<float>(p, 4), get<float>(p, 8), get<float>(p, 12), get<float>(p, 16));
        if (!q.coeffs().allFinite() || q.norm() < 0.5) break;  // an all-zero quaternion is no attitude
        t_us = sample_time_us(f, static_cast<std::int64_t>(get<std::uint32_t>(p, 0)) * 1000);
        sink_.on_attitude(AttitudeSample{t_us, q.normalized(), f.msgid == 30 ? "ATTITUDE" : "ATTITUDE_QUATERNION"});
        break;
      }
      default: break;
    }
  }

  void flush() {
    if (pending_.empty() || (!fw_said_ && pending_.size() < 2000)) return;
    std::vector<std::pair<mavlink::Frame, std::int64_t>> p;
    std::vector<std::uint64_t> at;
    p.swap(pending_);
    at.swap(pending_at_);
    fw_said_ = true;
    for (std::size_t k = 0; k < p.size(); ++k) {
      this->at(at[k]);
      handle(p[k].first, p[k].second);
    }
  }

  std::vector<std::pair<mavlink::Frame, std::int64_t>> pending_;
  std::vector<std::uint64_t> pending_at_;  // file offset of each pending record
  plugin::StreamChecks checks_;  // between the reader and the caller's sink
  SampleSink& sink_;
  ReaderOptions opt_;
  std::vector<std::uint8_t> buf_;
  std::size_t offset_ = 0, first_bad_ = 0;
  std::uint64_t position_ = 0;  // file offset of the record being handled
  std::int64_t utc_us_ = 0;     // the last SYSTEM_TIME's UTC (a date for the fixes after it)
  std::set<std::uint8_t> ground_stations_;  // systems whose HEARTBEAT says MAV_TYPE_GCS
  std::optional<std::pair<std::uint8_t, std::uint8_t>> attitude_from_;  // (sys, comp) of the first ATTITUDE*
  std::map<std::tuple<std::uint8_t, std::uint8_t, std::uint32_t>, plugin::DeviceClock> clocks_;  // (sys, comp, msgid)
  std::uint64_t frames_ = 0, bad_crc_ = 0, filtered_ = 0;
  bool fw_said_ = false, ardupilot_ = false;
  plugin::StreamIds<std::tuple<std::uint8_t, std::uint8_t, std::string, int>> streams_;
  std::map<std::tuple<std::uint8_t, std::uint32_t, int, std::uint8_t>, SensorId> stream_msg_;  // (sys, msgid, kind, comp)
  std::map<std::pair<std::uint8_t, std::uint32_t>, std::int32_t> intervals_us_;            // (sys, msgid) → interval
};

bool probe(std::span<const std::byte> head) {
  // A plausible big-endian µs timestamp (1990..2100 or boot-relative) followed by a start byte
  // and a valid frame.
  const auto* b = reinterpret_cast<const std::uint8_t*>(head.data());
  if (head.size() < 9 || (b[8] != 0xFE && b[8] != 0xFD)) return false;
  const std::size_t hdr = b[8] == 0xFD ? 10 : 6;
  if (head.size() < 8 + hdr) return false;
  const std::size_t total = hdr + b[9] + 2;
  // The next record should start with a timestamp then a start byte too (when it fits).
  if (head.size() >= 8 + total + 9) {
    const std::uint8_t nx = b[8 + total + 8];
    return nx == 0xFE || nx == 0xFD;
  }
  return true;
}

std::unique_ptr<Reader> create(SampleSink& sink, const ReaderOptions& o) { return std::make_unique<TlogReader>(sink, o); }

}  // namespace

void register_tlog(Registry& registry) {
  registry.add_reader(ReaderInfo{"tlog", "MAVLink telemetry log (8-byte BE time + frame)", &probe, &create});
}

}  // namespace imucal
