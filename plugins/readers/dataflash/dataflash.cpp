#include "plugins/readers/dataflash/dataflash.hpp"

#include "plugins/readers/dataflash/dataflash_format.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <tuple>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "imucal/flight_mag.hpp"
#include "imucal/gps_time.hpp"
#include "imucal/plugin/numeric.hpp"
#include "imucal/plugin/stream_checks.hpp"
#include "imucal/plugin/stream_ids.hpp"
#include "imucal/registry.hpp"

namespace imucal {
namespace {

using dataflash::Family;
using dataflash::Field;
using dataflash::Format;
using dataflash::value;

// The throttle from RCOU when the log has no CTUN throttle: the mean PWM of the motor channels
// (SERVOn_FUNCTION 33..40 or 82..85, Motor1..12; without SERVOn_FUNCTION, as Copter 3.x, the
// first four: a quad), kept until the end, then over the motors' range: MOT_PWM_MIN/MAX, else
// RC3_MIN/MAX (what ArduPilot takes when those are 0), else 1000..2000 µs; said in a warning.
class RcouThrottle {
 public:
  void add(const Format& f, const std::uint8_t* payload, std::int64_t t_us, const std::map<std::string, double>& params) {
    if (!planned_) plan(f, params);
    double sum = 0;
    int n = 0;
    for (const Field& c : cols_)
      if (const double pwm = value(c, payload); std::isfinite(pwm) && pwm > 0) sum += pwm, ++n;
    if (n > 0) pwm_.emplace_back(t_us, sum / n);
  }

  void emit(const std::map<std::string, double>& params, SampleSink& sink) const {
    if (pwm_.empty()) return;
    auto par = [&](const char* n) {
      auto it = params.find(n);
      return it == params.end() || !std::isfinite(it->second) ? 0.0 : it->second;
    };
    double lo = par("MOT_PWM_MIN"), hi = par("MOT_PWM_MAX");
    std::string from = "MOT_PWM_MIN/MAX";
    if (!(lo > 0 && hi > lo)) lo = par("RC3_MIN"), hi = par("RC3_MAX"), from = "RC3_MIN/MAX (MOT_PWM_MIN/MAX not set)";
    if (!(lo > 0 && hi > lo)) lo = 1000, hi = 2000, from = "the default (neither MOT_PWM_MIN/MAX nor RC3_MIN/MAX set)";
    for (const auto& [t, pwm] : pwm_) sink.on_throttle(ThrottleSample{t, std::clamp((pwm - lo) / (hi - lo), 0.0, 1.0)});
    sink.on_error(fmt::format("throttle from RCOU (no CTUN throttle logged): the mean of channels {} ({}), PWM {:.0f}..{:.0f} us from {}",
                              which_, servo_functions_ ? "SERVOn_FUNCTION motors" : "no SERVOn_FUNCTION: the first four, a quad", lo, hi, from),
                  true);
  }

 private:
  void plan(const Format& f, const std::map<std::string, double>& params) {
    planned_ = true;
    for (int ch = 1; ch <= 16; ++ch) {
      auto it = params.find("SERVO" + std::to_string(ch) + "_FUNCTION");
      if (it == params.end()) continue;
      servo_functions_ = true;
      const int fn = static_cast<int>(std::lround(it->second));
      if ((fn >= 33 && fn <= 40) || (fn >= 82 && fn <= 85)) chans_.push_back(ch);
    }
    if (!servo_functions_) chans_ = {1, 2, 3, 4};
    for (int ch : chans_) {
      const Field c = f.col("C" + std::to_string(ch)).present() ? f.col("C" + std::to_string(ch)) : f.col("Ch" + std::to_string(ch));
      cols_.push_back(c);
      which_ += (which_.empty() ? "" : ",") + std::to_string(ch);
    }
  }

  bool planned_ = false;  // the channels are chosen at the first RCOU (none: nothing is taken)
  std::vector<int> chans_;
  std::vector<Field> cols_;
  std::string which_;
  bool servo_functions_ = false;
  std::vector<std::pair<std::int64_t, double>> pwm_;
};

class DataflashReader final : public Reader {
 public:
  DataflashReader(SampleSink& sink, const ReaderOptions& o) : checks_(sink), sink_(checks_), opt_(o) {}

  void feed(std::span<const std::byte> bytes) override {
    // 1 MiB slices: memory stays flat however large the file (a 2 GB log is never held).
    const auto* p = reinterpret_cast<const std::uint8_t*>(bytes.data());
    for (std::size_t i = 0; i < bytes.size(); i += kSlice) {
      const std::size_t k = std::min(kSlice, bytes.size() - i);
      buf_.insert(buf_.end(), p + i, p + i + k);
      consume();
      buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(off_));
      base_ += off_;
      off_ = 0;
    }
  }
  static constexpr std::size_t kSlice = 1 << 20;

  void finish() override {
    at_end_ = true;
    consume();
    if (buf_.size() > off_)
      sink_.on_error("byte " + std::to_string(base_ + off_) + ": truncated last message (" + std::to_string(buf_.size() - off_) +
                         " bytes) dropped",
                     true);
    if (resyncs_ > 0)
      sink_.on_error(std::to_string(resyncs_) + " corrupt stretches skipped (" + std::to_string(skipped_) +
                         " bytes; first at byte " + std::to_string(first_bad_) + ")",
                     true);
    if (mag_seen_)
      sink_.on_error("MAG is logged corrected in whole milligauss: raw recovered with the logged offsets and COMPASS_* "
                     "parameters, +-0.5 mGauss quantisation",
                     true);
    if (!ctun_throttle_) rcou_.emit(params_, sink_);
    if (defined_ == 0) sink_.on_error("no FMT messages: not a DataFlash log", false);
    checks_.finish();
  }

 private:
  static constexpr int kFmt = 128;
  static constexpr int kFmtLength = 89;

  void consume() {
    const std::uint8_t* const data = buf_.data();
    const std::size_t size = buf_.size();
    while (true) {
      if (size - off_ < 3) return;
      const std::uint8_t* p = data + off_;
      if (p[0] != 0xA3 || p[1] != 0x95) {
        resync();
        continue;
      }
      const std::uint8_t id = p[2];
      const int len = id == kFmt ? kFmtLength : length_[id];
      if (len < 3) {  // an unknown id (0) or a damaged FMT's length
        resync();
        continue;
      }
      if (size - off_ < static_cast<std::size_t>(len)) return;
      // No checksums in DataFlash: a message counts only if the next one starts where it ends
      // (or the data end there), otherwise it was damaged and the reader resynchronises.
      const std::size_t next = off_ + static_cast<std::size_t>(len);
      if (size >= next + 2 && !(data[next] == 0xA3 && data[next + 1] == 0x95)) {
        resync();
        continue;
      }
      if (size < next + 2 && !at_end_) return;  // wait to see where the next one starts
      in_bad_ = false;
      if (id == kFmt) {
        fmt(p + 3);
      } else {
        checks_.at(base_ + off_);
        message(id, formats_[id], p + 3);
      }
      off_ = next;
    }
  }

  void resync() {
    if (resyncs_ == 0 || !in_bad_) {
      if (resyncs_ == 0) first_bad_ = base_ + off_;
      ++resyncs_;
      in_bad_ = true;
    }
    // Next A3 95 followed by FMT or a known id.
    std::size_t i = off_ + 1;
    while (i + 2 < buf_.size()) {
      if (buf_[i] == 0xA3 && buf_[i + 1] == 0x95 && (buf_[i + 2] == kFmt || length_[buf_[i + 2]] > 0)) break;
      ++i;
    }
    if (i + 2 >= buf_.size()) i = buf_.size() >= 2 ? buf_.size() - 2 : buf_.size();
    skipped_ += i - off_;
    off_ = i;
  }

  void fmt(const std::uint8_t* p) {
    std::uint8_t type = 0;
    Format f;
    if (p[0] == kFmt || !dataflash::parse_format(p, &type, &f)) return;
    if (length_[type] == 0) ++defined_;
    length_[type] = f.length;
    formats_[type] = std::move(f);
    ids_[type].clear();
  }

  static std::int64_t time_us(const Format& f, const std::uint8_t* p) {
    if (f.r.time_us.present()) return plugin::saturate<std::int64_t>(value(f.r.time_us, p));
    return f.r.time_ms.present() ? plugin::saturate<std::int64_t>(value(f.r.time_ms, p) * 1000) : 0;
  }

  // Instance: the I column, else the digit in IMU2/MAG3.
  static int instance(const Format& f, const std::uint8_t* p) {
    return f.r.inst.present() ? plugin::saturate<int>(value(f.r.inst, p)) : f.name_instance;
  }

  static Vec3 vec(const std::array<Field, 3>& c, const std::uint8_t* p) { return Vec3(value(c[0], p), value(c[1], p), value(c[2], p)); }

  // The stream of (message, instance, kind), announced once; cached per message type.
  SensorId stream(std::uint8_t type, int inst, SensorKind kind, bool calibrated) {
    for (const auto& [i, k, id] : ids_[type])
      if (i == inst && k == kind) return id;
    const std::string& msg = formats_[type].name;
    const SensorId id =
        streams_.get(std::make_tuple(msg, inst, static_cast<int>(kind)), StreamInfo{SensorId{kind, 0}, msg, inst, 0, calibrated}, sink_);
    ids_[type].emplace_back(inst, kind, id);
    return id;
  }

  double param(const std::string& n, double def) const {
    auto it = params_.find(n);
    return it == params_.end() ? def : it->second;
  }

  void message(std::uint8_t type, const Format& f, const std::uint8_t* p) {
    const dataflash::Roles& r = f.r;
    switch (f.family) {
      case Family::kOther: return;
      case Family::kParm: {
        if (!r.name.present() || !r.param_value.present()) return;
        std::size_t k = 0;
        const auto* name = reinterpret_cast<const char*>(p + r.name.offset);
        while (k < 16 && name[k] != 0) ++k;
        const std::string n(name, k);
        const double v = value(r.param_value, p);
        if (params_.emplace(n, v).second) ++params_version_;
        sink_.on_param(n, v);
        return;
      }
      case Family::kMsg: {
        if (!r.text.present() || fw_said_) return;
        std::size_t k = 0;
        const auto* text = reinterpret_cast<const char*>(p + r.text.offset);
        while (k < 64 && text[k] != 0) ++k;
        const std::string m(text, k);
        if (m.rfind("Ardu", 0) == 0 || m.find(" V") != std::string::npos) {
          sink_.on_info("version", m);
          fw_said_ = true;
        }
        return;
      }
      case Family::kImu: {
        const int inst = instance(f, p);
        const std::int64_t t = time_us(f, p);
        // A message type without these columns has no such stream; non-finite readings and
        // time out of order are counted and dropped by checks_.
        if (r.v1[0].present()) {
          const SensorId id = stream(type, inst, SensorKind::kAccel, true);
          sink_.on_sample(Sample{t, id, vec(r.v1, p)});
          if (r.temp.present()) sink_.on_temperature(TemperatureReading{t, id, value(r.temp, p)});
        }
        if (r.v2[0].present()) sink_.on_sample(Sample{t, stream(type, inst, SensorKind::kGyro, true), vec(r.v2, p)});
        return;
      }
      case Family::kBaro:
        if (r.press.present() && r.temp.present())
          sink_.on_baro(BaroReading{time_us(f, p), instance(f, p), 0, value(r.press, p), value(r.temp, p)});
        return;
      case Family::kAccGyr: {
        if (!r.v1[0].present()) return;
        const std::int64_t t = r.sample_us.present() ? plugin::saturate<std::int64_t>(value(r.sample_us, p)) : time_us(f, p);
        const SensorKind kind = f.name == "ACC" ? SensorKind::kAccel : SensorKind::kGyro;
        sink_.on_sample(Sample{t, stream(type, instance(f, p), kind, true), vec(r.v1, p)});
        return;
      }
      case Family::kMag: return mag(type, f, p);
      case Family::kFlight: return flight_message(f, p);
      case Family::kGps: return gps(f, p);
    }
  }

  // Undo the correction: m = M·(s·(raw + Ofs)) + MO  →  raw = M⁻¹(m − MO)/s − Ofs (mGauss).
  void mag(std::uint8_t type, const Format& f, const std::uint8_t* p) {
    const dataflash::Roles& r = f.r;
    if (!r.v1[0].present()) return;
    const int inst = instance(f, p);
    const std::int64_t t = time_us(f, p);
    const Vec3 m = vec(r.v1, p), ofs = vec(r.v2, p);
    Vec3 mo = vec(r.v3, p);
    if (!mo.allFinite()) mo = vec(r.v4, p);
    const MagUndo& u = mag_undo(inst);
    const Vec3 raw_mG = u.m_inv * (m - (mo.allFinite() ? mo : Vec3::Zero())) / u.scale - (ofs.allFinite() ? ofs : Vec3::Zero());
    mag_seen_ = true;
    sink_.on_sample(Sample{t, stream(type, inst, SensorKind::kMag, false), raw_mG / 1000.0});
  }

  struct MagUndo {
    int inst = 0;
    std::uint64_t version = 0;
    Mat3 m_inv = Mat3::Identity();
    double scale = 1;
  };
  // The COMPASS_* parameters of an instance, recomputed only when a new parameter arrived.
  const MagUndo& mag_undo(int inst) {
    MagUndo* u = nullptr;
    for (MagUndo& x : mag_undo_)
      if (x.inst == inst) u = &x;
    if (u == nullptr) u = &mag_undo_.emplace_back(MagUndo{inst, 0, Mat3::Identity(), 1});
    if (u->version == params_version_ + 1) return *u;
    const std::string sfx = inst == 0 ? "" : std::to_string(inst + 1);
    Mat3 M = Mat3::Identity();
    M(0, 0) = param("COMPASS_DIA" + sfx + "_X", 1);
    M(1, 1) = param("COMPASS_DIA" + sfx + "_Y", 1);
    M(2, 2) = param("COMPASS_DIA" + sfx + "_Z", 1);
    if (M.diagonal().isZero()) M.diagonal().setOnes();
    M(0, 1) = M(1, 0) = param("COMPASS_ODI" + sfx + "_X", 0);
    M(0, 2) = M(2, 0) = param("COMPASS_ODI" + sfx + "_Y", 0);
    M(1, 2) = M(2, 1) = param("COMPASS_ODI" + sfx + "_Z", 0);
    double s = param(inst == 0 ? "COMPASS_SCALE" : "COMPASS_SCALE" + sfx, 0);
    if (!(s >= 1 / 1.5 && s <= 1.5)) s = 1;
    u->m_inv = M.inverse();
    u->scale = s;
    u->version = params_version_ + 1;
    return *u;
  }

  void gps(const Format& f, const std::uint8_t* p) {
    const dataflash::Roles& r = f.r;
    GeoFix g;
    g.t_us = time_us(f, p);
    // GPS time: GWk/GMS (Copter 3.3 on), or Week/TimeMS with the boot time in T (about 2015).
    const bool old_week = !r.gwk.present() && r.week.present();
    if (old_week && r.boot_ms.present()) g.t_us = plugin::saturate<std::int64_t>(value(r.boot_ms, p) * 1000);
    g.utc_us = old_week ? utc_us_from_gps(value(r.week, p), value(r.time_ms_gps, p)) : utc_us_from_gps(value(r.gwk, p), value(r.gms, p));
    g.lat_deg = value(r.lat, p);
    g.lon_deg = value(r.lng, p);
    g.alt_m = value(r.alt, p);
    g.fix_type = r.status.present() ? plugin::saturate<int>(value(r.status, p)) : 0;
    g.source = f.name;
    if (std::isfinite(g.lat_deg) && std::isfinite(g.lon_deg) && (g.lat_deg != 0 || g.lon_deg != 0)) sink_.on_fix(g);
  }

  // The vehicle's attitude and the motors' load. Attitude: ATT, AHR2 and the EKF's Euler angles
  // (XKF1/NKF1/EKF1: degrees; older logs store centidegrees, which value() scales) or its
  // quaternion (XKQ/NKQ: Q1..Q4 = w, x, y, z, body to NED), core 0 only (the C column, or the
  // "1" of the older per-core names); each tagged with its message so the pipeline keeps the
  // best one. Battery current (BAT: amperes as a float; Copter 3.x CURR: centiamperes in an
  // integer column), first battery only. Throttle: CTUN ThO (0..1), Copter 3.x ThrOut (0..1000).
  void flight_message(const Format& f, const std::uint8_t* p) {
    const dataflash::Roles& r = f.r;
    const std::int64_t t = time_us(f, p);
    const std::string_view source = f.source;
    if (r.core.present() && value(r.core, p) != 0) return;  // another EKF core
    if (source == "ATT" || source == "AHR2" || source == "XKF1" || source == "NKF1" || source == "EKF1") {
      const double roll = value(r.roll, p), pitch = value(r.pitch, p), yaw = value(r.yaw, p);
      if (std::isfinite(roll) && std::isfinite(pitch) && std::isfinite(yaw))
        sink_.on_attitude(AttitudeSample{t, attitude_from_euler_deg(roll, pitch, yaw), source});
      return;
    }
    if (source.find('Q') != std::string_view::npos) {
      const Eigen::Quaterniond q(value(r.q[0], p), value(r.q[1], p), value(r.q[2], p), value(r.q[3], p));
      if (q.coeffs().allFinite() && q.norm() > 0.5) sink_.on_attitude(AttitudeSample{t, q.normalized(), source});
      return;
    }
    if (source == "RCOU") {
      if (!ctun_throttle_) rcou_.add(f, p, t, params_);
      return;
    }
    if (source == "CTUN") {
      if (!r.throttle.present()) return;
      const double thr = value(r.throttle, p) * (r.throttle.type == 'f' ? 1.0 : 0.001);
      if (std::isfinite(thr)) sink_.on_throttle(ThrottleSample{t, std::clamp(thr, 0.0, 1.0)}), ctun_throttle_ = true;
      return;
    }
    if (!r.curr.present() || (r.battery.present() && value(r.battery, p) != 0)) return;
    const char type = r.curr.type;
    const bool centi = type == 'h' || type == 'H' || type == 'i' || type == 'I';
    const double a = value(r.curr, p) * (centi ? 0.01 : 1.0);
    if (std::isfinite(a)) sink_.on_current(CurrentSample{t, a});
  }

  plugin::StreamChecks checks_;  // between the reader and the caller's sink
  SampleSink& sink_;
  ReaderOptions opt_;
  std::vector<std::uint8_t> buf_;
  std::size_t off_ = 0;
  std::uint64_t base_ = 0;
  std::array<Format, 256> formats_;
  std::array<int, 256> length_{};  // 0: no FMT for this id yet
  int defined_ = 0;
  std::array<std::vector<std::tuple<int, SensorKind, SensorId>>, 256> ids_;
  std::map<std::string, double> params_;  // the first value of each
  std::uint64_t params_version_ = 0;      // counts new names: the MAG undo is recomputed then
  std::vector<MagUndo> mag_undo_;
  plugin::StreamIds<std::tuple<std::string, int, int>> streams_;
  std::uint64_t resyncs_ = 0, skipped_ = 0, first_bad_ = 0;
  bool in_bad_ = false, mag_seen_ = false, fw_said_ = false, at_end_ = false;
  bool ctun_throttle_ = false;  // CTUN's throttle logged: RCOU not needed
  RcouThrottle rcou_;
};

bool probe(std::span<const std::byte> head) {
  const auto* b = reinterpret_cast<const std::uint8_t*>(head.data());
  return head.size() >= 3 && b[0] == 0xA3 && b[1] == 0x95 && b[2] == 128;
}

std::unique_ptr<Reader> create(SampleSink& sink, const ReaderOptions& o) {
  sink.on_info("firmware", "ardupilot");
  return std::make_unique<DataflashReader>(sink, o);
}

}  // namespace

void register_dataflash(Registry& registry) {
  registry.add_reader(ReaderInfo{"dataflash", "ArduPilot DataFlash (.bin)", &probe, &create});
}

}  // namespace imucal
