#include "plugins/readers/dataflash/dataflash.hpp"

#include "plugins/readers/dataflash/dataflash_decode.hpp"
#include "plugins/readers/dataflash/dataflash_format.hpp"
#include "plugins/readers/dataflash/dataflash_worker.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <map>
#include <memory>
#include <thread>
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
  DataflashReader(SampleSink& sink, const ReaderOptions& o) : checks_(sink), sink_(checks_), opt_(o) {
    threads_ = o.threads == 0 ? std::max(1u, std::thread::hardware_concurrency()) : o.threads;
  }

  // The caller's bytes are decoded where they are; only a message cut by the chunk's end is
  // kept (in tail_) and completed from the start of the next chunk.
  void feed(std::span<const std::byte> bytes) override {
    const auto* p = reinterpret_cast<const std::uint8_t*>(bytes.data());
    std::size_t n = bytes.size();
    while (!tail_.empty() && n > 0) {
      const std::size_t old = tail_.size(), k = std::min(n, kBridge);
      tail_.insert(tail_.end(), p, p + k);
      p += k, n -= k;
      const std::size_t off = consume(tail_.data(), tail_.size());
      if (off >= old) {  // past the kept bytes: go on in the caller's
        const std::size_t back = tail_.size() - off;
        p -= back, n += back;
        tail_.clear();
      } else {
        tail_.erase(tail_.begin(), tail_.begin() + static_cast<std::ptrdiff_t>(off));
      }
    }
    if (!tail_.empty()) return;
    const std::size_t off = consume(p, n);
    tail_.assign(p + off, p + n);
  }
  // Bytes of a new chunk appended to the kept ones: more than a message (255) and the next
  // header, so the kept message is settled within them.
  static constexpr std::size_t kBridge = 1024;

  void finish() override {
    at_end_ = true;
    const std::size_t off = consume(tail_.data(), tail_.size());
    if (tail_.size() > off)
      sink_.on_error("byte " + std::to_string(base_) + ": truncated last message (" + std::to_string(tail_.size() - off) +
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
  // Messages decoded per batch: large enough that handing a batch over costs little, small
  // enough that its decoded numbers stay in cache.
  static constexpr std::size_t kBatch = 8192;
  // A chunk this large is decoded on two threads (a small one is not worth the hand-over).
  static constexpr std::size_t kParallelBytes = 64 << 10;

  struct Msg {
    const std::uint8_t* payload;
    std::uint64_t pos;  // file offset of its header
    std::uint8_t type;
  };
  struct Batch {
    std::vector<Msg> msgs;
    std::vector<dataflash::Decoded> decoded;
    std::atomic<std::size_t> next{0};  // the first message no thread has taken yet
  };
  // Messages a thread takes at a time from a batch being decoded.
  static constexpr std::size_t kShare = 512;

  // One pass over data[0, size) (base_ its file offset): finds the messages (resynchronising on
  // damage), applies FMTs at once and queues the others, decoded in batches (on the worker when
  // there is one) and emitted in order; all of it is emitted before it returns. Returns the
  // bytes used; the rest waits for more data (or is the truncated end).
  std::size_t consume(const std::uint8_t* data, std::size_t size) {
    parallel_ = threads_ >= 2 && size >= kParallelBytes;
    std::size_t off = 0;
    while (true) {
      if (size - off < 3) break;
      const std::uint8_t* p = data + off;
      if (p[0] != 0xA3 || p[1] != 0x95) {
        off = resync(data, size, off);
        continue;
      }
      const std::uint8_t id = p[2];
      const int len = id == kFmt ? kFmtLength : length_[id];
      if (len < 3) {  // an unknown id (0) or a damaged FMT's length
        off = resync(data, size, off);
        continue;
      }
      if (size - off < static_cast<std::size_t>(len)) break;
      // No checksums in DataFlash: a message counts only if the next one starts where it ends
      // (or the data end there), otherwise it was damaged and the reader resynchronises.
      const std::size_t next = off + static_cast<std::size_t>(len);
      if (size >= next + 2 && !(data[next] == 0xA3 && data[next + 1] == 0x95)) {
        off = resync(data, size, off);
        continue;
      }
      if (size < next + 2 && !at_end_) break;  // wait to see where the next one starts
      in_bad_ = false;
      if (id == kFmt) {
        drain();  // the queued messages were decoded with the old definition
        fmt(p + 3);
      } else if (formats_[id].family == Family::kParm) {
        // A parameter can change the MAG undo the decoding threads apply: the messages before
        // it are emitted first, it at once.
        drain();
        checks_.at(base_ + off);
        parm(formats_[id], p + 3);
      } else if (formats_[id].family != Family::kOther) {
        scan_.msgs.push_back(Msg{p + 3, base_ + off, id});
        if (scan_.msgs.size() == kBatch) advance();
      }
      off = next;
    }
    drain();
    base_ += off;
    return off;
  }

  std::size_t resync(const std::uint8_t* data, std::size_t size, std::size_t off) {
    if (resyncs_ == 0 || !in_bad_) {
      if (resyncs_ == 0) first_bad_ = base_ + off;
      ++resyncs_;
      in_bad_ = true;
    }
    // Next A3 95 followed by FMT or a known id.
    std::size_t i = off + 1;
    while (i + 2 < size) {
      if (data[i] == 0xA3 && data[i + 1] == 0x95 && (data[i + 2] == kFmt || length_[data[i + 2]] > 0)) break;
      ++i;
    }
    if (i + 2 >= size) i = size >= 2 ? size - 2 : size;
    skipped_ += i - off;
    return i;
  }

  // Decodes what is left of the batch, kShare messages at a time (both threads may run this).
  void decode(Batch& b) const {
    const std::size_t n = b.msgs.size();
    for (std::size_t i0; (i0 = b.next.fetch_add(kShare, std::memory_order_relaxed)) < n;)
      for (std::size_t i = i0; i < std::min(n, i0 + kShare); ++i) {
        const Msg& m = b.msgs[i];
        const Format& f = formats_[m.type];
        if (dataflash::decoded_off_thread(f)) dataflash::decode(f, m.payload, undo_, &b.decoded[i], wanted_.data());
      }
  }

  // The scanned batch is decoded on the worker while the one decoded before is emitted; then
  // this thread helps with the rest of the decoding.
  void advance() {
    scan_.decoded.resize(scan_.msgs.size());
    scan_.next.store(0, std::memory_order_relaxed);
    refresh_undo();
    const bool two = parallel_ && scan_.msgs.size() > kShare;
    if (two && !worker_) worker_ = std::make_unique<dataflash::Worker>();
    if (two) worker_->start([this] { decode(scan_); });
    emit(ready_);
    decode(scan_);
    if (two) worker_->wait();
    std::swap(ready_.msgs, scan_.msgs);
    std::swap(ready_.decoded, scan_.decoded);
    scan_.msgs.clear();
  }

  void drain() {
    if (!scan_.msgs.empty()) advance();
    emit(ready_);
    ready_.msgs.clear();
  }

  void emit(const Batch& b) {
    for (std::size_t i = 0; i < b.msgs.size(); ++i) emit(b.msgs[i], b.decoded[i]);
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

  static Vec3 vec3(const dataflash::Decoded& d, std::size_t at) { return Vec3(d.v[at], d.v[at + 1], d.v[at + 2]); }

  // What a message gives, in the log's order: from its decoded numbers, or (PARM, MSG, RCOU:
  // what depends on the log so far) from its bytes.
  void emit(const Msg& m, const dataflash::Decoded& d) {
    const Format& f = formats_[m.type];
    const dataflash::Roles& r = f.r;
    const std::uint8_t* p = m.payload;
    checks_.at(m.pos);
    switch (f.family) {
      case Family::kOther: return;
      case Family::kParm: return parm(f, p);  // (emitted by consume())
      case Family::kMsg: {
        if (!r.text.present() || fw_said_) return;
        std::size_t k = 0;
        const auto* text = reinterpret_cast<const char*>(p + r.text.offset);
        while (k < 64 && text[k] != 0) ++k;
        const std::string msg(text, k);
        if (msg.rfind("Ardu", 0) == 0 || msg.find(" V") != std::string::npos) {
          sink_.on_info("version", msg);
          fw_said_ = true;
        }
        return;
      }
      case Family::kImu: {
        // A message type without these columns has no such stream; non-finite readings and
        // time out of order are counted and dropped by checks_.
        if (r.v1[0].present()) {
          const SensorId id = stream(m.type, d.inst, SensorKind::kAccel, true);
          sink_.on_sample(Sample{d.t_us, id, vec3(d, 0)});
          if (r.temp.present()) sink_.on_temperature(TemperatureReading{d.t_us, id, d.v[6]});
        }
        if (r.v2[0].present()) sink_.on_sample(Sample{d.t_us, stream(m.type, d.inst, SensorKind::kGyro, true), vec3(d, 3)});
        return;
      }
      case Family::kBaro:
        if (r.press.present() && r.temp.present()) sink_.on_baro(BaroReading{d.t_us, d.inst, 0, d.v[0], d.v[1]});
        return;
      case Family::kAccGyr:
        if (!r.v1[0].present()) return;
        sink_.on_sample(Sample{d.t_us, stream(m.type, d.inst, f.is_acc ? SensorKind::kAccel : SensorKind::kGyro, true), vec3(d, 0)});
        return;
      case Family::kMag: return mag(m.type, d);
      case Family::kFlight: return flight_message(f, p, d);
      case Family::kGps:
        if (d.out) {
          GeoFix g;
          g.t_us = d.t_us;
          g.utc_us = d.utc_us;
          g.lat_deg = d.v[0], g.lon_deg = d.v[1], g.alt_m = d.v[2];
          g.fix_type = d.inst;
          g.source = f.name;
          sink_.on_fix(g);
        }
        return;
    }
  }

  void parm(const Format& f, const std::uint8_t* p) {
    const dataflash::Roles& r = f.r;
    if (!r.name.present() || !r.param_value.present()) return;
    std::size_t k = 0;
    const auto* name = reinterpret_cast<const char*>(p + r.name.offset);
    while (k < 16 && name[k] != 0) ++k;
    const std::string n(name, k);
    const double v = value(r.param_value, p);
    if (params_.emplace(n, v).second) ++params_version_;
    sink_.on_param(n, v);
  }

  // Undo the correction: m = M·(s·(raw + Ofs)) + MO  →  raw = M⁻¹(m − MO)/s − Ofs (mGauss);
  // done by decode() when it had the instance's undo, else here.
  void mag(std::uint8_t type, const dataflash::Decoded& d) {
    if (!formats_[type].r.v1[0].present()) return;
    const Vec3 raw_gauss = d.out ? vec3(d, 0) : dataflash::mag_raw_gauss(mag_undo(d.inst), vec3(d, 0), vec3(d, 3), vec3(d, 6));
    mag_seen_ = true;
    sink_.on_sample(Sample{d.t_us, stream(type, d.inst, SensorKind::kMag, false), raw_gauss});
  }

  // The undo of the instances decode() met without one, for the batch about to be decoded
  // (no PARM inside a batch: the parameters stand for all of it).
  void refresh_undo() {
    for (int i = 0; i < dataflash::kUndoInstances; ++i) {
      const auto k = static_cast<std::size_t>(i);
      if (!wanted_[k].load(std::memory_order_relaxed) || (undo_[k] != nullptr && undo_version_[k] == params_version_)) continue;
      undo_table_[k] = mag_undo(i);
      undo_version_[k] = params_version_;
      undo_[k] = &undo_table_[k];
    }
  }

  struct MagUndo : dataflash::MagUndo {
    int inst = 0;
    std::uint64_t version = 0;
  };
  // The COMPASS_* parameters of an instance, recomputed only when a new parameter arrived.
  const MagUndo& mag_undo(int inst) {
    MagUndo* u = nullptr;
    for (MagUndo& x : mag_undo_)
      if (x.inst == inst) u = &x;
    if (u == nullptr) {
      u = &mag_undo_.emplace_back();
      u->inst = inst;
    }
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

  // The vehicle's attitude and the motors' load. Attitude: ATT, AHR2 and the EKF's Euler angles
  // (XKF1/NKF1/EKF1: degrees; older logs store centidegrees, which value() scales) or its
  // quaternion (XKQ/NKQ: Q1..Q4 = w, x, y, z, body to NED), core 0 only (the C column, or the
  // "1" of the older per-core names); each tagged with its message so the pipeline keeps the
  // best one. Battery current (BAT: amperes as a float; Copter 3.x CURR: centiamperes in an
  // integer column), first battery only. Throttle: CTUN ThO (0..1), Copter 3.x ThrOut (0..1000).
  // All but RCOU decoded in dataflash_decode.cpp.
  void flight_message(const Format& f, const std::uint8_t* p, const dataflash::Decoded& d) {
    switch (f.flight) {
      case dataflash::Flight::kRcou: {
        const dataflash::Roles& r = f.r;
        const std::int64_t t = dataflash::time_us(f, p);
        if (r.core.present() && value(r.core, p) != 0) return;  // another EKF core
        if (!ctun_throttle_) rcou_.add(f, p, t, params_);
        return;
      }
      case dataflash::Flight::kEuler: case dataflash::Flight::kQuaternion:
        if (d.out) {
          Eigen::Quaterniond q;
          q.coeffs() << d.v[0], d.v[1], d.v[2], d.v[3];
          sink_.on_attitude(AttitudeSample{d.t_us, q, f.source});
        }
        return;
      case dataflash::Flight::kCtun:
        if (d.out) sink_.on_throttle(ThrottleSample{d.t_us, d.v[0]}), ctun_throttle_ = true;
        return;
      case dataflash::Flight::kCurrent:
        if (d.out) sink_.on_current(CurrentSample{d.t_us, d.v[0]});
        return;
      case dataflash::Flight::kNone: return;
    }
  }

  plugin::StreamChecks checks_;  // between the reader and the caller's sink
  SampleSink& sink_;
  ReaderOptions opt_;
  unsigned threads_ = 1;
  std::vector<std::uint8_t> tail_;  // bytes not yet used (a message cut by the chunk's end)
  std::uint64_t base_ = 0;          // file offset of the data consume() is given
  std::array<Format, 256> formats_;
  std::array<int, 256> length_{};  // 0: no FMT for this id yet
  int defined_ = 0;
  Batch scan_, ready_;  // being found / decoded, waiting to be emitted
  bool parallel_ = false;
  std::unique_ptr<dataflash::Worker> worker_;
  std::array<dataflash::MagUndo, dataflash::kUndoInstances> undo_table_;  // what undo_ points to
  std::array<std::uint64_t, dataflash::kUndoInstances> undo_version_{};   // params_version_ it was made at
  dataflash::MagUndos undo_{};                                            // read by decode()
  mutable std::array<std::atomic<bool>, dataflash::kUndoInstances> wanted_{};  // set by decode()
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
