#include "plugins/readers/dataflash/dataflash.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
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

int char_size(char c) {
  switch (c) {
    case 'b': case 'B': case 'M': return 1;
    case 'h': case 'H': case 'c': case 'C': case 'g': return 2;
    case 'i': case 'I': case 'f': case 'e': case 'E': case 'L': case 'n': return 4;
    case 'q': case 'Q': case 'd': return 8;
    case 'N': return 16;
    case 'Z': case 'a': return 64;
    default: return -1;
  }
}

double half_to_double(std::uint16_t h) {
  const int e = (h >> 10) & 0x1F, m = h & 0x3FF;
  const double s = (h & 0x8000) ? -1 : 1;
  if (e == 0) return s * std::ldexp(m, -24);
  if (e == 31) return m ? NAN : s * INFINITY;
  return s * std::ldexp(m + 1024, e - 25);
}

struct Column {
  std::string name;
  char type = 0;
  int offset = 0;
};

struct Fmt {
  std::string name;
  int length = 0;  // whole message, including the 3 header bytes
  std::vector<Column> cols;
  int col(const std::string& n) const {
    for (std::size_t i = 0; i < cols.size(); ++i)
      if (cols[i].name == n) return static_cast<int>(i);
    return -1;
  }
};

std::string cstr(const std::uint8_t* p, std::size_t n) {
  std::size_t k = 0;
  while (k < n && p[k] != 0) ++k;
  return std::string(reinterpret_cast<const char*>(p), k);
}

// The throttle from RCOU when the log has no CTUN throttle: the mean PWM of the motor channels
// (SERVOn_FUNCTION 33..40 or 82..85, Motor1..12; without SERVOn_FUNCTION, as Copter 3.x, the
// first four: a quad), kept until the end, then over the motors' range: MOT_PWM_MIN/MAX, else
// RC3_MIN/MAX (what ArduPilot takes when those are 0), else 1000..2000 µs; said in a warning.
class RcouThrottle {
 public:
  /// `column(c)`: the message's value in column c (NaN for -1).
  template <class ColumnValue>
  void add(const Fmt& f, std::int64_t t_us, const std::map<std::string, double>& params, ColumnValue column) {
    if (cols_.empty()) plan(f, params);
    double sum = 0;
    int n = 0;
    for (int c : cols_)
      if (const double pwm = column(c); std::isfinite(pwm) && pwm > 0) sum += pwm, ++n;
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
  void plan(const Fmt& f, const std::map<std::string, double>& params) {
    for (int ch = 1; ch <= 16; ++ch) {
      auto it = params.find("SERVO" + std::to_string(ch) + "_FUNCTION");
      if (it == params.end()) continue;
      servo_functions_ = true;
      const int fn = static_cast<int>(std::lround(it->second));
      if ((fn >= 33 && fn <= 40) || (fn >= 82 && fn <= 85)) chans_.push_back(ch);
    }
    if (!servo_functions_) chans_ = {1, 2, 3, 4};
    for (int ch : chans_) {
      const int c = f.col("C" + std::to_string(ch)) >= 0 ? f.col("C" + std::to_string(ch)) : f.col("Ch" + std::to_string(ch));
      cols_.push_back(c);
      which_ += (which_.empty() ? "" : ",") + std::to_string(ch);
    }
    if (cols_.empty()) cols_.push_back(-1);  // no motor channel: planned, nothing taken
  }

  std::vector<int> chans_, cols_;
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
    if (formats_.size() <= 1) sink_.on_error("no FMT messages: not a DataFlash log", false);
    checks_.finish();
  }

 private:
  void consume() {
    while (true) {
      if (buf_.size() - off_ < 3) return;
      const std::uint8_t* p = buf_.data() + off_;
      if (p[0] != 0xA3 || p[1] != 0x95) {
        resync();
        continue;
      }
      const std::uint8_t id = p[2];
      int len = 0;
      if (id == 128) {
        len = 89;
      } else {
        auto it = formats_.find(id);
        if (it == formats_.end()) {
          resync();
          continue;
        }
        len = it->second.length;
      }
      if (len < 3) {
        resync();
        continue;
      }
      if (buf_.size() - off_ < static_cast<std::size_t>(len)) return;
      // No checksums in DataFlash: a message counts only if the next one starts where it ends
      // (or the data end there), otherwise it was damaged and the reader resynchronises.
      const std::size_t next = off_ + static_cast<std::size_t>(len);
      if (buf_.size() >= next + 2 && !(buf_[next] == 0xA3 && buf_[next + 1] == 0x95)) {
        resync();
        continue;
      }
      if (buf_.size() < next + 2 && !at_end_) return;  // wait to see where the next one starts
      if (id == 128) {
        fmt(p + 3);
      } else {
        checks_.at(base_ + off_);
        message(formats_[id], p + 3);
      }
      off_ += static_cast<std::size_t>(len);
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
      if (buf_[i] == 0xA3 && buf_[i + 1] == 0x95 && (buf_[i + 2] == 128 || formats_.count(buf_[i + 2]))) break;
      ++i;
    }
    if (i + 2 >= buf_.size()) i = buf_.size() >= 2 ? buf_.size() - 2 : buf_.size();
    skipped_ += i - off_;
    off_ = i;
  }

  void fmt(const std::uint8_t* p) {
    in_bad_ = false;
    Fmt f;
    const std::uint8_t type = p[0];
    f.length = p[1];
    f.name = cstr(p + 2, 4);
    const std::string format = cstr(p + 6, 16);
    const std::string labels = cstr(p + 22, 64);
    if (type == 128) return;
    int off = 0;
    std::size_t lp = 0;
    for (char c : format) {
      const int sz = char_size(c);
      if (sz < 0) return;  // unknown format character: cannot decode this type
      // More format characters than labels (a damaged FMT): the extra columns go unnamed.
      std::string label;
      if (lp <= labels.size()) {
        std::size_t comma = labels.find(',', lp);
        if (comma == std::string::npos) comma = labels.size();
        label = labels.substr(lp, comma - lp);
        lp = comma + 1;
      }
      f.cols.push_back(Column{label, c, off});
      off += sz;
    }
    if (off + 3 != f.length) return;  // inconsistent FMT: ignore the type
    formats_[type] = f;
  }

  double num(const Fmt& f, const std::uint8_t* p, int col) const {
    if (col < 0) return NAN;
    const Column& c = f.cols[static_cast<std::size_t>(col)];
    const std::uint8_t* q = p + c.offset;
    auto rd = [&](auto v) {
      std::memcpy(&v, q, sizeof v);
      return v;
    };
    switch (c.type) {
      case 'b': return rd(std::int8_t{});
      case 'B': case 'M': return rd(std::uint8_t{});
      case 'h': return rd(std::int16_t{});
      case 'H': return rd(std::uint16_t{});
      case 'i': return rd(std::int32_t{});
      case 'I': return rd(std::uint32_t{});
      case 'q': return static_cast<double>(rd(std::int64_t{}));
      case 'Q': return static_cast<double>(rd(std::uint64_t{}));
      case 'f': return rd(float{});
      case 'd': return rd(double{});
      case 'g': return half_to_double(rd(std::uint16_t{}));
      case 'c': return rd(std::int16_t{}) * 0.01;   // legacy scaled types
      case 'C': return rd(std::uint16_t{}) * 0.01;
      case 'e': return rd(std::int32_t{}) * 0.01;
      case 'E': return rd(std::uint32_t{}) * 0.01;
      case 'L': return rd(std::int32_t{}) * 1e-7;
      default: return NAN;
    }
  }

  std::int64_t time_us(const Fmt& f, const std::uint8_t* p) const {
    const int us = f.col("TimeUS");
    if (us >= 0) return plugin::saturate<std::int64_t>(num(f, p, us));
    const int ms = f.col("TimeMS");
    return ms >= 0 ? plugin::saturate<std::int64_t>(num(f, p, ms) * 1000) : 0;
  }

  // Instance: the I column, else the digit in IMU2/MAG3.
  int instance(const Fmt& f, const std::uint8_t* p, const std::string& base) const {
    const int i = f.col("I");
    if (i >= 0) return plugin::saturate<int>(num(f, p, i));
    if (f.name.size() > base.size()) return std::atoi(f.name.c_str() + base.size()) - 1;
    return 0;
  }

  SensorId stream(const std::string& msg, int inst, SensorKind kind, bool calibrated) {
    return streams_.get(std::make_tuple(msg, inst, static_cast<int>(kind)), StreamInfo{SensorId{kind, 0}, msg, inst, 0, calibrated},
                        sink_);
  }

  double param(const std::string& n, double def) const {
    auto it = params_.find(n);
    return it == params_.end() ? def : it->second;
  }

  void message(const Fmt& f, const std::uint8_t* p) {
    in_bad_ = false;
    const std::string& n = f.name;
    if (n == "PARM") {
      const int c = f.col("Name"), v = f.col("Value");
      if (c < 0 || v < 0) return;
      const std::string name = cstr(p + f.cols[static_cast<std::size_t>(c)].offset, 16);
      const double value = num(f, p, v);
      if (!params_.count(name)) params_[name] = value;
      sink_.on_param(name, value);
      return;
    }
    if (n == "MSG") {
      const int c = f.col("Message");
      if (c >= 0 && !fw_said_) {
        const std::string m = cstr(p + f.cols[static_cast<std::size_t>(c)].offset, 64);
        if (m.rfind("Ardu", 0) == 0 || m.find(" V") != std::string::npos) {
          sink_.on_info("version", m);
          fw_said_ = true;
        }
      }
      return;
    }
    if (n.rfind("IMU", 0) == 0 && (n.size() == 3 || std::isdigit(static_cast<unsigned char>(n[3])))) {
      const int inst = instance(f, p, "IMU");
      const std::int64_t t = time_us(f, p);
      const Vec3 g(num(f, p, f.col("GyrX")), num(f, p, f.col("GyrY")), num(f, p, f.col("GyrZ")));
      const Vec3 a(num(f, p, f.col("AccX")), num(f, p, f.col("AccY")), num(f, p, f.col("AccZ")));
      // A message type without these columns has no such stream; non-finite readings and time
      // out of order are counted and dropped by checks_.
      const int tc = f.col("T") >= 0 ? f.col("T") : f.col("Temp");
      if (f.col("AccX") >= 0) {
        const SensorId id = stream(n, inst, SensorKind::kAccel, true);
        sink_.on_sample(Sample{t, id, a});
        if (tc >= 0) sink_.on_temperature(TemperatureReading{t, id, num(f, p, tc)});
      }
      if (f.col("GyrX") >= 0) sink_.on_sample(Sample{t, stream(n, inst, SensorKind::kGyro, true), g});
      return;
    }
    if (n.rfind("BARO", 0) == 0 && (n.size() == 4 || std::isdigit(static_cast<unsigned char>(n[4])))) {
      const int pc = f.col("Press"), tc = f.col("Temp");
      if (pc >= 0 && tc >= 0) sink_.on_baro(BaroReading{time_us(f, p), instance(f, p, "BARO"), 0, num(f, p, pc), num(f, p, tc)});
      return;
    }
    if (n == "ACC" || n == "GYR") {
      const int inst = instance(f, p, n);
      const int su = f.col("SampleUS");
      const std::int64_t t = su >= 0 ? plugin::saturate<std::int64_t>(num(f, p, su)) : time_us(f, p);
      const std::string pre = n == "ACC" ? "Acc" : "Gyr";
      const Vec3 v(num(f, p, f.col(pre + "X")), num(f, p, f.col(pre + "Y")), num(f, p, f.col(pre + "Z")));
      if (f.col(pre + "X") >= 0) sink_.on_sample(Sample{t, stream(n, inst, n == "ACC" ? SensorKind::kAccel : SensorKind::kGyro, true), v});
      return;
    }
    if (n.rfind("MAG", 0) == 0 && (n.size() == 3 || std::isdigit(static_cast<unsigned char>(n[3])))) {
      const int inst = instance(f, p, "MAG");
      const std::int64_t t = time_us(f, p);
      const Vec3 m(num(f, p, f.col("MagX")), num(f, p, f.col("MagY")), num(f, p, f.col("MagZ")));
      const Vec3 ofs(num(f, p, f.col("OfsX")), num(f, p, f.col("OfsY")), num(f, p, f.col("OfsZ")));
      Vec3 mo(num(f, p, f.col("MOX")), num(f, p, f.col("MOY")), num(f, p, f.col("MOZ")));
      if (!mo.allFinite()) mo = Vec3(num(f, p, f.col("MOfsX")), num(f, p, f.col("MOfsY")), num(f, p, f.col("MOfsZ")));
      if (f.col("MagX") < 0) return;
      // Undo the correction: m = M·(s·(raw + Ofs)) + MO  →  raw = M⁻¹(m − MO)/s − Ofs (mGauss).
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
      const Vec3 raw_mG = M.inverse() * (m - (mo.allFinite() ? mo : Vec3::Zero())) / s - (ofs.allFinite() ? ofs : Vec3::Zero());
      mag_seen_ = true;
      sink_.on_sample(Sample{t, stream(n.size() > 3 ? n : "MAG", inst, SensorKind::kMag, false), raw_mG / 1000.0});
      return;
    }
    if (n == "ATT" || n == "BAT" || n == "CURR" || n == "AHR2" || n == "CTUN" || n == "EKF1" || n == "NKF1" || n == "XKF1" ||
        n == "NKQ" || n == "XKQ" || n == "NKQ1" || n == "XKQ1" || n == "RCOU") {
      flight_message(f, p);
      return;
    }
    if (n == "GPS" || n == "GPS2") {
      GeoFix g;
      g.t_us = time_us(f, p);
      // GPS time: GWk/GMS (Copter 3.3 on), or Week/TimeMS with the boot time in T (about 2015).
      const bool old_week = f.col("GWk") < 0 && f.col("Week") >= 0;
      if (old_week && f.col("T") >= 0) g.t_us = plugin::saturate<std::int64_t>(num(f, p, f.col("T")) * 1000);
      g.utc_us = old_week ? utc_us_from_gps(num(f, p, f.col("Week")), num(f, p, f.col("TimeMS")))
                          : utc_us_from_gps(num(f, p, f.col("GWk")), num(f, p, f.col("GMS")));
      g.lat_deg = num(f, p, f.col("Lat"));
      g.lon_deg = num(f, p, f.col("Lng"));
      g.alt_m = num(f, p, f.col("Alt"));
      const int st = f.col("Status");
      g.fix_type = st >= 0 ? plugin::saturate<int>(num(f, p, st)) : 0;
      g.source = n;
      if (std::isfinite(g.lat_deg) && std::isfinite(g.lon_deg) && (g.lat_deg != 0 || g.lon_deg != 0)) sink_.on_fix(g);
      return;
    }
  }

  // The message name as a string literal (AttitudeSample keeps a view of it).
  static std::string_view flight_source(const std::string& n) {
    for (std::string_view k : {"ATT", "AHR2", "XKF1", "NKF1", "EKF1", "XKQ", "NKQ", "XKQ1", "NKQ1", "CTUN", "BAT", "CURR", "RCOU"})
      if (n == k) return k;
    return {};
  }

  // The vehicle's attitude and the motors' load. Attitude: ATT, AHR2 and the EKF's Euler angles
  // (XKF1/NKF1/EKF1: degrees; older logs store centidegrees, which num() scales) or its
  // quaternion (XKQ/NKQ: Q1..Q4 = w, x, y, z, body to NED), core 0 only (the C column, or the
  // "1" of the older per-core names); each tagged with its message so the pipeline keeps the
  // best one. Battery current (BAT: amperes as a float; Copter 3.x CURR: centiamperes in an
  // integer column), first battery only. Throttle: CTUN ThO (0..1), Copter 3.x ThrOut (0..1000).
  void flight_message(const Fmt& f, const std::uint8_t* p) {
    const std::int64_t t = time_us(f, p);
    const std::string_view source = flight_source(f.name);
    if (source.empty()) return;
    if (f.col("C") >= 0 && num(f, p, f.col("C")) != 0) return;  // another EKF core
    if (source == "ATT" || source == "AHR2" || source == "XKF1" || source == "NKF1" || source == "EKF1") {
      const double r = num(f, p, f.col("Roll")), pi = num(f, p, f.col("Pitch")), y = num(f, p, f.col("Yaw"));
      if (std::isfinite(r) && std::isfinite(pi) && std::isfinite(y))
        sink_.on_attitude(AttitudeSample{t, attitude_from_euler_deg(r, pi, y), source});
      return;
    }
    if (source.find('Q') != std::string_view::npos) {
      const Eigen::Quaterniond q(num(f, p, f.col("Q1")), num(f, p, f.col("Q2")), num(f, p, f.col("Q3")), num(f, p, f.col("Q4")));
      if (q.coeffs().allFinite() && q.norm() > 0.5) sink_.on_attitude(AttitudeSample{t, q.normalized(), source});
      return;
    }
    if (source == "RCOU") {
      if (!ctun_throttle_) rcou_.add(f, t, params_, [&](int c) { return num(f, p, c); });
      return;
    }
    if (source == "CTUN") {
      const int c = f.col("ThO") >= 0 ? f.col("ThO") : f.col("ThrOut");
      if (c < 0) return;
      const char type = f.cols[static_cast<std::size_t>(c)].type;
      const double thr = num(f, p, c) * (type == 'f' ? 1.0 : 0.001);
      if (std::isfinite(thr)) sink_.on_throttle(ThrottleSample{t, std::clamp(thr, 0.0, 1.0)}), ctun_throttle_ = true;
      return;
    }
    const int c = f.col("Curr");
    const int inst = f.col("Inst") >= 0 ? f.col("Inst") : f.col("Instance") >= 0 ? f.col("Instance") : f.col("I");
    if (c < 0 || (inst >= 0 && num(f, p, inst) != 0)) return;
    const char type = f.cols[static_cast<std::size_t>(c)].type;
    const bool centi = type == 'h' || type == 'H' || type == 'i' || type == 'I';
    const double a = num(f, p, c) * (centi ? 0.01 : 1.0);
    if (std::isfinite(a)) sink_.on_current(CurrentSample{t, a});
  }

  plugin::StreamChecks checks_;  // between the reader and the caller's sink
  SampleSink& sink_;
  ReaderOptions opt_;
  std::vector<std::uint8_t> buf_;
  std::size_t off_ = 0;
  std::uint64_t base_ = 0;
  std::map<int, Fmt> formats_{{128, Fmt{"FMT", 89, {}}}};
  std::map<std::string, double> params_;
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
