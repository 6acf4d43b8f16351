#include "plugins/readers/ulog/ulog.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>

#include <fmt/format.h>

#include "imucal/plugin/chunk_feeder.hpp"
#include "imucal/plugin/numeric.hpp"
#include "imucal/plugin/stream_checks.hpp"
#include "imucal/plugin/stream_ids.hpp"
#include "imucal/registry.hpp"

namespace imucal {
namespace {

// sensor_packed() on (tests turn it off to compare every callback with get()'s decode).
std::atomic<bool> g_packed{true};

constexpr std::uint8_t kMagic[7] = {0x55, 0x4C, 0x6F, 0x67, 0x01, 0x12, 0x35};

struct Field {
  std::string type, name;
  int count = 1;    // array length (1 for scalars)
  int offset = 0;   // resolved later
};

struct Format {
  std::vector<Field> fields;
  int size = -1;    // resolved later; -2 while resolving (cycle guard)
};

// ULog's basic field types, once: the name in a format, how it is decoded, its size in bytes.
enum class T : std::uint8_t { kNone, kF32, kF64, kI8, kU8, kI16, kU16, kI32, kU32, kI64, kU64, kCount };

struct BasicType {
  std::string_view name;
  T code;
  int size;
};
constexpr BasicType kBasicTypes[] = {
    {"float", T::kF32, 4},     {"double", T::kF64, 8},    {"int8_t", T::kI8, 1},   {"uint8_t", T::kU8, 1},
    {"bool", T::kU8, 1},       {"char", T::kU8, 1},       {"int16_t", T::kI16, 2}, {"uint16_t", T::kU16, 2},
    {"int32_t", T::kI32, 4},   {"uint32_t", T::kU32, 4},  {"int64_t", T::kI64, 8}, {"uint64_t", T::kU64, 8}};

T type_code(std::string_view t) {
  for (const BasicType& b : kBasicTypes)
    if (b.name == t) return b.code;
  return T::kNone;
}

// Sizes by code (0 for kNone), from the table; get() looks one up for every field it reads.
constexpr auto kCodeSize = [] {
  std::array<int, static_cast<std::size_t>(T::kCount)> s{};
  for (const BasicType& b : kBasicTypes) s[static_cast<std::size_t>(b.code)] = b.size;
  return s;
}();

inline int code_size(T t) { return t < T::kCount ? kCodeSize[static_cast<std::size_t>(t)] : 0; }

// 0 for a type that is not basic (a nested format).
int basic_size(std::string_view t) { return code_size(type_code(t)); }

// Decoding without string compares: this runs for every field of every sample.
[[gnu::always_inline]] inline double read_code(const std::uint8_t* p, T t) {
  auto rd = [&](auto v) {
    std::memcpy(&v, p, sizeof v);
    return static_cast<double>(v);
  };
  switch (t) {
    case T::kF32: return rd(float{});
    case T::kF64: return rd(double{});
    case T::kI8: return rd(std::int8_t{});
    case T::kU8: return rd(std::uint8_t{});
    case T::kI16: return rd(std::int16_t{});
    case T::kU16: return rd(std::uint16_t{});
    case T::kI32: return rd(std::int32_t{});
    case T::kU32: return rd(std::uint32_t{});
    case T::kI64: return rd(std::int64_t{});
    case T::kU64: return rd(std::uint64_t{});
    default: return NAN;
  }
}

struct Slot {
  int offset = -1;
  std::string type;
  T code = T::kNone;
  bool ok() const { return offset >= 0; }
};

double read_num(const std::uint8_t* p, std::string_view t) { return read_code(p, type_code(t)); }

// What to take from a subscribed topic.
struct Topic {
  std::string name;
  int multi_id = 0;
  int size = 0;
  enum Kind { kIgnore, kSensor, kCombined, kVehicleMag, kGps, kBaro, kAttitude, kBattery, kMotors, kOutputs } kind = kIgnore;
  SensorKind sensor = SensorKind::kAccel;
  bool calibrated = false;
  Slot t, t_sample, device_id, x, y, z, temp;            // sensor_*
  Slot pressure;                                         // sensor_baro
  Slot acc, gyr, mag, acc_rel, mag_rel;                  // sensor_combined arrays (first element)
  Slot lat, lon, alt, fix, lat_deg, lon_deg, alt_msl_m, utc;  // GPS
  Slot q, current;                                       // vehicle_attitude q[4], battery_status
  Slot motors;                                           // actuator_motors control[n]
  int motor_count = 0;
  Slot outputs;                                          // actuator_outputs output[n] (PWM, µs)
  int output_count = 0;
  bool packed = false;          // sensor_*: the common layout (sensor_packed)
  std::size_t packed_end = 0;   // bytes the packed fields need
  std::optional<SensorId> ids[3];                        // accel, gyro, mag streams (created lazily)
};

class UlogReader final : public Reader {
 public:
  UlogReader(SampleSink& sink, const ReaderOptions& o) : checks_(sink), sink_(checks_), opt_(o) {}

  void feed(std::span<const std::byte> bytes) override {
    if (failed_) return;
    feeder_.feed(bytes, [this](const std::uint8_t* p, std::size_t n, std::uint64_t abs, bool end) {
      return parse(p, n, abs, end);
    });
  }

  void finish() override {
    finish_messages();
    checks_.finish();
  }

 private:
  void finish_messages() {
    if (failed_) return;
    feeder_.finish([this](const std::uint8_t* p, std::size_t n, std::uint64_t abs, bool end) {
      return parse(p, n, abs, end);
    });
    if (failed_) return;
    if (!header_done_) {
      fail("byte 0: truncated ULog header (" + std::to_string(feeder_.pending()) + " bytes)");
      return;
    }
    if (feeder_.pending() > 0) {
      sink_.on_error("byte " + std::to_string(feeder_.offset()) + ": truncated last message (" +
                         std::to_string(feeder_.pending()) + " bytes) dropped",
                     true);
    }
    // A topic may be subscribed and never logged: the outputs only when no motor data came.
    if (!motor_data_ && !output_throttles_.empty()) {
      for (const ThrottleSample& x : output_throttles_) sink_.on_throttle(x);
      sink_.on_error(outputs_note_, true);
    }
    if (dropouts_ > 0) {
      sink_.on_error(std::to_string(dropouts_) + " dropouts (" + std::to_string(dropout_ms_) +
                         " ms of data lost); rates and holds are not computed across them",
                     true);
    }
  }

  void fail(const std::string& why) {
    failed_ = true;
    sink_.on_error(why, false);
  }

  // Consumes complete messages of data[0..n) (file offset abs0); returns the bytes used.
  std::size_t parse(const std::uint8_t* data, std::size_t n, std::uint64_t abs0, bool /*at_end*/) {
    std::size_t off = 0;
    if (abs0 < skip_to_) {
      // Jumping to an appended-data offset.
      const std::uint64_t k = std::min<std::uint64_t>(n, skip_to_ - abs0);
      off = static_cast<std::size_t>(k);
      if (off == n) return n;
    }
    if (!header_done_) {
      if (n < 16) return 0;
      if (std::memcmp(data, kMagic, 7) != 0) {
        fail("byte 0: not a ULog file (bad magic)");
        return n;
      }
      version_ = data[7];
      if (version_ > 1) sink_.on_error("ULog version " + std::to_string(version_) + " is newer than known (1); reading anyway", true);
      header_done_ = true;
      off = 16;
      sink_.on_info("firmware", "px4");
    }
    while (!failed_) {
      const std::uint64_t abs = abs0 + off;
      // Appended data: a message that would run past the next appended offset was cut there.
      while (abs >= next_cut_) ++next_append_, update_cut();
      if (n - off < 3) return off;
      std::uint16_t size = 0;
      std::memcpy(&size, data + off, 2);
      const std::uint8_t type = data[off + 2];
      const std::uint64_t end = abs + 3 + size;
      if (end > next_cut_) {
        sink_.on_error("byte " + std::to_string(abs) + ": message cut by appended data at byte " +
                           std::to_string(next_cut_) + "; resuming there",
                       true);
        skip_to_ = next_cut_;
        ++next_append_, update_cut();
        const std::uint64_t k = std::min<std::uint64_t>(n - off, skip_to_ - abs);
        off += static_cast<std::size_t>(k);
        if (off == n) return n;
        continue;
      }
      if (n - off < 3u + size) return off;
      if (type == 'D') {  // nearly every message: decoded here, not through handle()'s switch
        checks_.at(abs);
        data_message(data + off + 3, size, abs);
      } else {
        handle(type, data + off + 3, size, abs);
      }
      off += 3u + size;
    }
    return n;
  }

  void parse_format(const std::string& text) {
    const auto colon = text.find(':');
    if (colon == std::string::npos || colon == 0) return;
    Format f;
    const std::string name = text.substr(0, colon);
    std::size_t pos = colon + 1;
    while (pos < text.size()) {
      std::size_t semi = text.find(';', pos);
      if (semi == std::string::npos) semi = text.size();
      const std::string item = text.substr(pos, semi - pos);
      pos = semi + 1;
      const auto sp = item.find(' ');
      if (sp == std::string::npos) continue;
      Field fd;
      fd.type = item.substr(0, sp);
      fd.name = item.substr(sp + 1);
      const auto br = fd.type.find('[');
      if (br != std::string::npos) {
        fd.count = std::max(0, std::atoi(fd.type.c_str() + br + 1));
        fd.type = fd.type.substr(0, br);
      }
      if (fd.count > 65535) fd.count = 0;  // hostile sizes
      f.fields.push_back(fd);
    }
    formats_[name] = f;
  }

  // Size of a format, resolving nested types; -1 when unknown or cyclic.
  int resolve(const std::string& name, int depth = 0) {
    auto it = formats_.find(name);
    if (it == formats_.end() || depth > 32) return -1;
    Format& f = it->second;
    if (f.size >= 0) return f.size;
    if (f.size == -2) return -1;
    f.size = -2;
    long off = 0;
    for (Field& fd : f.fields) {
      fd.offset = static_cast<int>(off);
      int es = basic_size(fd.type);
      if (es == 0) es = resolve(fd.type, depth + 1);
      if (es < 0) {
        f.size = -1;
        return -1;
      }
      off += static_cast<long>(es) * fd.count;
      if (off > 65535) {
        f.size = -1;
        return -1;
      }
    }
    f.size = static_cast<int>(off);
    return f.size;
  }

  Slot slot(const std::string& topic, const std::string& field) {
    auto it = formats_.find(topic);
    if (it == formats_.end()) return {};
    for (const Field& fd : it->second.fields) {
      if (fd.name == field && basic_size(fd.type) > 0) return Slot{fd.offset, fd.type, type_code(fd.type)};
    }
    return {};
  }
  bool has_field(const std::string& topic, const std::string& field) {
    auto it = formats_.find(topic);
    if (it == formats_.end()) return false;
    for (const Field& fd : it->second.fields)
      if (fd.name == field) return true;
    return false;
  }

  void subscribe(int multi_id, int msg_id, const std::string& name) {
    Topic t;
    t.name = name;
    t.multi_id = multi_id;
    t.size = resolve(name);
    if (t.size < 0) {
      sink_.on_error("topic " + name + ": its format cannot be resolved; ignored", true);
      keep_topic(msg_id, t);
      return;
    }
    t.t = slot(name, "timestamp");
    t.t_sample = slot(name, "timestamp_sample");
    if (name == "sensor_accel" || name == "sensor_gyro" || name == "sensor_mag") {
      t.kind = Topic::kSensor;
      t.sensor = name == "sensor_accel" ? SensorKind::kAccel : name == "sensor_gyro" ? SensorKind::kGyro : SensorKind::kMag;
      // 2017-era drivers applied the calibration themselves (their formats carry x_raw).
      t.calibrated = has_field(name, "x_raw");
      t.device_id = slot(name, "device_id");
      t.x = slot(name, "x");
      t.y = slot(name, "y");
      t.z = slot(name, "z");
      if (t.sensor != SensorKind::kMag) t.temp = slot(name, "temperature");
      if (!t.x.ok() || !t.y.ok() || !t.z.ok()) t.kind = Topic::kIgnore;
      plan_packed(t);
    } else if (name == "sensor_baro") {
      t.kind = Topic::kBaro;
      t.device_id = slot(name, "device_id");
      t.pressure = slot(name, "pressure");
      t.temp = slot(name, "temperature");
      if (!t.pressure.ok() || !t.temp.ok()) t.kind = Topic::kIgnore;
    } else if (name == "sensor_combined") {
      t.kind = Topic::kCombined;
      t.calibrated = true;
      t.acc = slot(name, "accelerometer_m_s2");
      t.gyr = slot(name, "gyro_rad");
      t.mag = slot(name, "magnetometer_ga");
      t.acc_rel = slot(name, "accelerometer_timestamp_relative");
      t.mag_rel = slot(name, "magnetometer_timestamp_relative");
      // Arrays: slot() skips them, find their offsets by hand.
      for (const Field& fd : formats_[name].fields) {
        if (fd.name == "accelerometer_m_s2" && fd.count == 3) t.acc = Slot{fd.offset, fd.type, type_code(fd.type)};
        if (fd.name == "gyro_rad" && fd.count == 3) t.gyr = Slot{fd.offset, fd.type, type_code(fd.type)};
        if (fd.name == "magnetometer_ga" && fd.count == 3) t.mag = Slot{fd.offset, fd.type, type_code(fd.type)};
      }
    } else if (name == "vehicle_magnetometer") {
      t.kind = Topic::kVehicleMag;
      t.calibrated = true;
      t.device_id = slot(name, "device_id");
      for (const Field& fd : formats_[name].fields)
        if (fd.name == "magnetometer_ga" && fd.count == 3) t.mag = Slot{fd.offset, fd.type, type_code(fd.type)};
      if (!t.mag.ok()) t.kind = Topic::kIgnore;
    } else if (name == "vehicle_attitude" || name == "battery_status" || name == "actuator_motors" || name == "actuator_controls_0" ||
               name == "actuator_outputs") {
      subscribe_flight(t);
    } else if (name == "vehicle_gps_position" || name == "sensor_gps") {
      t.kind = Topic::kGps;
      t.lat = slot(name, "lat");
      t.lon = slot(name, "lon");
      t.alt = slot(name, "alt");
      t.lat_deg = slot(name, "latitude_deg");
      t.lon_deg = slot(name, "longitude_deg");
      t.alt_msl_m = slot(name, "altitude_msl_m");
      t.fix = slot(name, "fix_type");
      t.utc = slot(name, "time_utc_usec");
    }
    keep_topic(msg_id, t);
  }
  void keep_topic(int msg_id, const Topic& t) {
    Topic& kept = topics_[msg_id] = t;
    const auto i = static_cast<std::size_t>(msg_id);
    if (i >= by_id_.size()) by_id_.resize(i + 1, nullptr);
    by_id_[i] = &kept;  // std::map's elements stay where they are
  }

  // The vehicle's attitude (q: w, x, y, z, body to NED), the first battery's current (A) and the
  // throttle: the mean of actuator_motors' controls (0..1 each; NaN marks an unused motor), or
  // older logs' actuator_controls_0 control[3].
  void subscribe_flight(Topic& t) {
    if (t.multi_id != 0) return;
    if (t.name == "vehicle_attitude") {
      for (const Field& fd : formats_[t.name].fields)
        if (fd.name == "q" && fd.count == 4) t.q = Slot{fd.offset, fd.type, type_code(fd.type)};
      if (t.q.ok()) t.kind = Topic::kAttitude;
    } else if (t.name == "actuator_motors" || t.name == "actuator_controls_0") {
      // Before actuator_motors (PX4 1.13): actuator_controls_0's control[3], the thrust command
      // PX4's own power compensation took as throttle.
      const bool controls = t.name == "actuator_controls_0";
      for (const Field& fd : formats_[t.name].fields)
        if (fd.name == "control" && fd.count >= (controls ? 4 : 1))
          t.motors = Slot{fd.offset + (controls ? 3 * code_size(type_code(fd.type)) : 0), fd.type, type_code(fd.type)},
          t.motor_count = controls ? 1 : fd.count;
      if (t.motors.ok()) t.kind = Topic::kMotors;
      motors_topic_ = motors_topic_ || (t.motors.ok() && !controls);
    } else if (t.name == "actuator_outputs") {
      for (const Field& fd : formats_[t.name].fields)
        if (fd.name == "output" && fd.count >= 1) t.outputs = Slot{fd.offset, fd.type, type_code(fd.type)}, t.output_count = fd.count;
      if (t.outputs.ok()) t.kind = Topic::kOutputs;
    } else {
      t.current = slot(t.name, "current_a");
      if (t.current.ok()) t.kind = Topic::kBattery;
    }
  }
  void flight_data(const Topic& t, const std::uint8_t* d, std::size_t dn, std::int64_t t_us) {
    if (t.kind == Topic::kBattery) {
      const double a = get(d, dn, t.current);
      if (std::isfinite(a) && a >= 0) sink_.on_current(CurrentSample{t_us, a});  // -1: not measured
      return;
    }
    if (t.kind == Topic::kOutputs) {
      if (!motor_data_) output_throttle(t, d, dn, t_us);
      return;
    }
    if (t.kind == Topic::kMotors) {
      if (motors_topic_ && t.name == "actuator_controls_0") return;  // actuator_motors is the better
      double sum = 0;
      int n = 0;
      for (int i = 0; i < t.motor_count; ++i)
        if (const double c = get(d, dn, t.motors, i); std::isfinite(c)) sum += c, ++n;
      if (n > 0) sink_.on_throttle(ThrottleSample{t_us, std::clamp(sum / n, 0.0, 1.0)}), motor_data_ = true;
      return;
    }
    const Eigen::Quaterniond q(get(d, dn, t.q, 0), get(d, dn, t.q, 1), get(d, dn, t.q, 2), get(d, dn, t.q, 3));
    if (q.coeffs().allFinite() && q.norm() > 0.5) sink_.on_attitude(AttitudeSample{t_us, q.normalized(), "vehicle_attitude"});
  }

  // No data from actuator_motors or actuator_controls_0: the throttle from the motors' PWM in
  // actuator_outputs (main outputs, instance 0): the outputs whose PWM_MAIN_FUNCn is a motor
  // (101..112), else outputs 1..4 (a quad); each over its range PWM_MAIN_MINn/MAXn, else
  // PWM_MAIN_MIN/MAX, else PWM_MIN/MAX (older PX4), else 1000..2000 µs; the mean of the motors.
  void output_throttle(const Topic& t, const std::uint8_t* d, std::size_t dn, std::int64_t t_us) {
    if (motor_outputs_.empty()) plan_motor_outputs(t.output_count);
    double sum = 0;
    int n = 0;
    for (const auto& [i, lo, hi] : motor_outputs_)
      if (const double pwm = i < 0 ? std::nan("") : get(d, dn, t.outputs, i); std::isfinite(pwm) && pwm > 0) sum += std::clamp((pwm - lo) / (hi - lo), 0.0, 1.0), ++n;
    if (n > 0) output_throttles_.push_back(ThrottleSample{t_us, sum / n});
  }

  void plan_motor_outputs(int count) {
    auto par = [&](const std::string& n) {
      auto it = pwm_params_.find(n);
      return it == pwm_params_.end() ? -1.0 : it->second;
    };
    bool funcs = false;
    for (int i = 0; i < count; ++i) {
      const double f = par("PWM_MAIN_FUNC" + std::to_string(i + 1));
      funcs = funcs || f >= 0;
      if (f >= 101 && f <= 112) motor_outputs_.push_back({i, 0, 0});
    }
    if (!funcs)
      for (int i = 0; i < std::min(count, 4); ++i) motor_outputs_.push_back({i, 0, 0});
    std::string range;
    for (auto& [i, lo, hi] : motor_outputs_) {
      const std::string k = std::to_string(i + 1);
      std::string from = "PWM_MAIN_MIN" + k + "/MAX" + k;
      lo = par("PWM_MAIN_MIN" + k), hi = par("PWM_MAIN_MAX" + k);
      if (!(lo > 0 && hi > lo)) lo = par("PWM_MAIN_MIN"), hi = par("PWM_MAIN_MAX"), from = "PWM_MAIN_MIN/MAX";
      if (!(lo > 0 && hi > lo)) lo = par("PWM_MIN"), hi = par("PWM_MAX"), from = "PWM_MIN/MAX";
      if (!(lo > 0 && hi > lo)) lo = 1000, hi = 2000, from = "the default";
      if (range.empty()) range = fmt::format("{:.0f}..{:.0f} us ({})", lo, hi, from);
    }
    std::string which;
    for (const auto& m : motor_outputs_) which += (which.empty() ? "" : ",") + std::to_string(std::get<0>(m) + 1);
    outputs_note_ = fmt::format("throttle from actuator_outputs (no actuator_motors or actuator_controls_0): outputs {} ({}), PWM {}", which,
                                funcs ? "PWM_MAIN_FUNCn motors" : "no PWM_MAIN_FUNCn: the first four, a quad", range);
    if (motor_outputs_.empty()) motor_outputs_.push_back({-1, 1000, 2000});  // none: planned, nothing taken
  }

  SensorId stream(Topic& t, int which, SensorKind kind, std::uint32_t device) {
    return t.ids[which] ? *t.ids[which] : new_stream(t, which, kind, device);
  }
  // Once per stream: out of the per-message path.
  [[gnu::noinline]] SensorId new_stream(Topic& t, int which, SensorKind kind, std::uint32_t device) {
    t.ids[which] = streams_.get(std::make_tuple(t.name, t.multi_id, which),
                                StreamInfo{SensorId{kind, 0}, t.name, t.multi_id, device, t.calibrated}, sink_);
    return *t.ids[which];
  }

  // Inlined: it runs for every field of every message (a call per field was a fifth of --list).
  [[gnu::always_inline]] double get(const std::uint8_t* p, std::size_t n, const Slot& s, int index = 0) const {
    if (!s.ok()) return NAN;
    const std::size_t es = static_cast<std::size_t>(code_size(s.code));
    const std::size_t o = static_cast<std::size_t>(s.offset) + es * static_cast<std::size_t>(index);
    if (o + es > n) return NAN;  // trailing padding not written, or a short message
    return read_code(p + o, s.code);
  }

  [[gnu::always_inline]] void data_message(const std::uint8_t* p, std::size_t n, std::uint64_t abs) {
    if (n < 2) return;
    std::uint16_t msg_id = 0;
    std::memcpy(&msg_id, p, 2);
    // Topics interleave message by message: a table by msg_id, not a map search each time.
    Topic* t = msg_id < by_id_.size() ? by_id_[msg_id] : nullptr;
    if (t == nullptr) {
      if (unknown_ids_++ == 0) sink_.on_error("byte " + std::to_string(abs) + ": data for an unsubscribed msg_id; skipped", true);
      return;
    }
    // PX4's usual sensor_* messages decoded here, in the message loop; the rest out of line.
    if (t->packed && sensor_packed(*t, p + 2, n - 2)) return;
    data_for(*t, p, n);
  }

  // PX4's own sensor_* layout (uint64 timestamps, uint32 device_id, float readings), whole:
  // loads without get()'s type switch and bounds check per field, the same conversions (a
  // quarter of a --list's CPU).
  void plan_packed(Topic& t) const {
    auto is = [](const Slot& s, T code) { return s.ok() && s.code == code; };
    auto absent_or = [&](const Slot& s, T code) { return !s.ok() || s.code == code; };
    t.packed = packed_on_ && t.kind == Topic::kSensor && is(t.t, T::kU64) &&
               absent_or(t.t_sample, T::kU64) && absent_or(t.device_id, T::kU32) && is(t.x, T::kF32) && is(t.y, T::kF32) &&
               is(t.z, T::kF32) && absent_or(t.temp, T::kF32);
    for (const Slot* s : {&t.t, &t.t_sample, &t.device_id, &t.x, &t.y, &t.z, &t.temp})
      if (s->ok()) t.packed_end = std::max(t.packed_end, static_cast<std::size_t>(s->offset + code_size(s->code)));
  }
  [[gnu::always_inline]] bool sensor_packed(Topic& t, const std::uint8_t* d, std::size_t dn) {
    if (dn < t.packed_end) return false;  // a short message: get() gives NaN for what is missing
    auto at = [d](const Slot& s, auto v) {
      std::memcpy(&v, d + s.offset, sizeof v);
      return v;
    };
    const std::uint64_t ts = at(t.t, std::uint64_t{});
    const std::uint64_t tss = t.t_sample.ok() ? at(t.t_sample, std::uint64_t{}) : ts;
    const std::uint64_t pick = tss > 0 ? tss : ts;
    // saturate(double(pick)) as get() has it, without the conversions where a double is exact.
    const std::int64_t t_us =
        pick < (std::uint64_t{1} << 53) ? static_cast<std::int64_t>(pick) : plugin::saturate<std::int64_t>(static_cast<double>(pick));
    // A uint32 device_id is itself after the round trip through double.
    const SensorId id = t.ids[0] ? *t.ids[0] : new_stream(t, 0, t.sensor, t.device_id.ok() ? at(t.device_id, std::uint32_t{}) : 0);
    checks_.on_sample(Sample{t_us, id, Vec3(at(t.x, float{}), at(t.y, float{}), at(t.z, float{}))});
    if (t.temp.ok()) checks_.on_temperature(TemperatureReading{t_us, id, at(t.temp, float{})});
    return true;
  }

  [[gnu::noinline]] void data_for(Topic& t, const std::uint8_t* p, std::size_t n) {
    if (t.kind == Topic::kIgnore) return;
    const std::uint8_t* d = p + 2;
    const std::size_t dn = n - 2;
    const double ts = get(d, dn, t.t);
    if (!std::isfinite(ts)) return;
    const double tss = t.t_sample.ok() ? get(d, dn, t.t_sample) : ts;
    const std::int64_t t_us = plugin::saturate<std::int64_t>(std::isfinite(tss) && tss > 0 ? tss : ts);
    // Non-finite readings and time out of order are counted and dropped by checks_.
    // Straight to checks_ (a final class: no virtual call for every sample).
    auto emit = [&](SensorId id, std::int64_t tt, const Vec3& v) { checks_.on_sample(Sample{tt, id, v}); };
    switch (t.kind) {
      case Topic::kSensor: {
        const double dev = t.device_id.ok() ? get(d, dn, t.device_id) : 0;
        const SensorId id = stream(t, 0, t.sensor, std::isfinite(dev) ? plugin::saturate<std::uint32_t>(dev) : 0);
        emit(id, t_us, Vec3(get(d, dn, t.x), get(d, dn, t.y), get(d, dn, t.z)));
        if (t.temp.ok()) checks_.on_temperature(TemperatureReading{t_us, id, get(d, dn, t.temp)});
        break;
      }
      case Topic::kBaro: {
        const double dev = t.device_id.ok() ? get(d, dn, t.device_id) : 0;
        double pressure_pa = get(d, dn, t.pressure);
        if (pressure_pa < 2000) pressure_pa *= 100;  // PX4 before 1.13 logged hPa (mbar)
        sink_.on_baro(BaroReading{t_us, t.multi_id, std::isfinite(dev) ? plugin::saturate<std::uint32_t>(dev) : 0, pressure_pa,
                                  get(d, dn, t.temp)});
        break;
      }
      case Topic::kCombined: {
        const std::int64_t tg = plugin::saturate<std::int64_t>(ts);
        if (t.gyr.ok())
          emit(stream(t, 1, SensorKind::kGyro, 0), tg, Vec3(get(d, dn, t.gyr, 0), get(d, dn, t.gyr, 1), get(d, dn, t.gyr, 2)));
        if (t.acc.ok()) {
          const double rel = t.acc_rel.ok() ? get(d, dn, t.acc_rel) : 0;
          emit(stream(t, 0, SensorKind::kAccel, 0), tg + plugin::saturate<std::int64_t>(std::isfinite(rel) ? rel : 0),
               Vec3(get(d, dn, t.acc, 0), get(d, dn, t.acc, 1), get(d, dn, t.acc, 2)));
        }
        if (t.mag.ok()) {
          // Old layout: the mag is repeated between updates; keep it only when it is new.
          const double rel = t.mag_rel.ok() ? get(d, dn, t.mag_rel) : 0;
          const std::int64_t tm = tg + plugin::saturate<std::int64_t>(std::isfinite(rel) ? rel : 0);
          if (tm != last_combined_mag_t_) {
            last_combined_mag_t_ = tm;
            emit(stream(t, 2, SensorKind::kMag, 0), tm, Vec3(get(d, dn, t.mag, 0), get(d, dn, t.mag, 1), get(d, dn, t.mag, 2)));
          }
        }
        break;
      }
      case Topic::kVehicleMag: {
        const double dev = t.device_id.ok() ? get(d, dn, t.device_id) : 0;
        emit(stream(t, 2, SensorKind::kMag, std::isfinite(dev) ? plugin::saturate<std::uint32_t>(dev) : 0), t_us,
             Vec3(get(d, dn, t.mag, 0), get(d, dn, t.mag, 1), get(d, dn, t.mag, 2)));
        break;
      }
      case Topic::kAttitude:
      case Topic::kBattery:
      case Topic::kMotors:
      case Topic::kOutputs: flight_data(t, d, dn, t_us); break;
      case Topic::kGps: {
        GeoFix g;
        g.t_us = plugin::saturate<std::int64_t>(ts);
        g.source = t.name;
        if (t.lat_deg.ok()) {
          g.lat_deg = get(d, dn, t.lat_deg);
          g.lon_deg = get(d, dn, t.lon_deg);
          g.alt_m = get(d, dn, t.alt_msl_m);
        } else {
          g.lat_deg = get(d, dn, t.lat) * 1e-7;
          g.lon_deg = get(d, dn, t.lon) * 1e-7;
          g.alt_m = get(d, dn, t.alt) * 1e-3;
        }
        g.fix_type = plugin::saturate<int>(get(d, dn, t.fix));
        // UTC µs (0 until the receiver has the time); a double holds it exactly until 2255.
        const double utc = t.utc.ok() ? get(d, dn, t.utc) : 0;
        g.utc_us = std::isfinite(utc) && utc > 0 ? plugin::saturate<std::int64_t>(utc) : 0;
        if (std::isfinite(g.lat_deg) && std::isfinite(g.lon_deg)) sink_.on_fix(g);
        break;
      }
      default: break;
    }
  }

  // "type name" key and its value bytes (I, P messages).
  void info(const std::uint8_t* p, std::size_t n, bool param) {
    if (n < 1) return;
    const std::size_t kl = p[0];
    if (1 + kl > n) return;
    const std::string key(reinterpret_cast<const char*>(p + 1), kl);
    const auto sp = key.find(' ');
    if (sp == std::string::npos) return;
    std::string type = key.substr(0, sp);
    const std::string name = key.substr(sp + 1);
    const std::uint8_t* v = p + 1 + kl;
    const std::size_t vn = n - 1 - kl;
    if (param) {
      if ((type == "int32_t" || type == "float") && vn >= 4) sink_.on_param(name, read_num(v, type));
      if ((type == "int32_t" || type == "float") && vn >= 4 && name.rfind("PWM_", 0) == 0) pwm_params_[name] = read_num(v, type);
      return;
    }
    if (type.rfind("char[", 0) == 0) {
      std::string s(reinterpret_cast<const char*>(v), vn);
      s = s.substr(0, s.find('\0'));
      sink_.on_info(name, s);
    } else if (basic_size(type) > 0 && vn >= static_cast<std::size_t>(basic_size(type))) {
      const double x = read_num(v, type);
      std::string b;
      if (name == "ver_sw_release") {
        // 0xMMmmpptt: major, minor, patch, type.
        const auto rel = static_cast<unsigned long long>(plugin::saturate<std::uint32_t>(x));  // a damaged file may hold any number
        b = fmt::format("{}.{}.{}", (rel >> 24) & 0xFF, (rel >> 16) & 0xFF, (rel >> 8) & 0xFF);
        sink_.on_info("version", b);
      } else {
        b = fmt::format("{:.17g}", x);
      }
      sink_.on_info(name, b);
    }
  }

  void handle(std::uint8_t type, const std::uint8_t* p, std::size_t n, std::uint64_t abs) {
    switch (type) {
      case 'B': {
        if (n < 40) return;
        // Only bit 0 of incompat[0] (appended data) is defined.
        bool unknown = (p[8] & ~1u) != 0;
        for (int k = 9; k < 16; ++k) unknown = unknown || p[k] != 0;
        if (unknown) return fail("byte " + std::to_string(abs) + ": the log sets incompatible flag bits this reader does not know; refusing it");
        if (p[8] & 1) {
          for (int k = 0; k < 3; ++k) {
            std::uint64_t o = 0;
            std::memcpy(&o, p + 16 + 8 * k, 8);
            if (o != 0) appended_.push_back(o), update_cut();
          }
        }
        break;
      }
      case 'F': parse_format(std::string(reinterpret_cast<const char*>(p), n)); break;
      case 'I': info(p, n, false); break;
      case 'P': info(p, n, true); break;
      case 'A': {
        if (n < 3) return;
        std::uint16_t id = 0;
        std::memcpy(&id, p + 1, 2);
        subscribe(p[0], id, std::string(reinterpret_cast<const char*>(p + 3), n - 3));
        break;
      }
      case 'R': {
        if (n < 2) return;
        std::uint16_t id = 0;
        std::memcpy(&id, p, 2);
        topics_.erase(id);
        if (id < by_id_.size()) by_id_[id] = nullptr;
        break;
      }
      case 'O': {
        if (n < 2) return;
        std::uint16_t ms = 0;
        std::memcpy(&ms, p, 2);
        ++dropouts_;
        dropout_ms_ += ms;
        break;
      }
      default: break;  // M, Q, L, C, S and unknown types: nothing imucal needs
    }
  }

  const bool packed_on_ = g_packed.load(std::memory_order_relaxed);
  plugin::StreamChecks checks_;  // between the reader and the caller's sink
  SampleSink& sink_;
  ReaderOptions opt_;
  plugin::ChunkFeeder feeder_;
  std::uint64_t skip_to_ = 0;
  bool header_done_ = false, failed_ = false;
  bool motors_topic_ = false;  // actuator_motors subscribed: actuator_controls_0 not taken
  bool motor_data_ = false;  // actuator_motors or actuator_controls_0 gave a throttle: actuator_outputs not taken
  std::map<std::string, double> pwm_params_;  // PWM_* (actuator_outputs' motors and range)
  std::vector<std::tuple<int, double, double>> motor_outputs_;  // output index, PWM min, max
  std::string outputs_note_;
  std::vector<ThrottleSample> output_throttles_;  // kept until the end (see motor_data_)
  int version_ = 0;
  std::vector<std::uint64_t> appended_;
  std::size_t next_append_ = 0;
  // appended_[next_append_], or none: one compare per message instead of two vector look-ups.
  std::uint64_t next_cut_ = UINT64_MAX;
  void update_cut() { next_cut_ = next_append_ < appended_.size() ? appended_[next_append_] : UINT64_MAX; }
  std::map<std::string, Format> formats_;
  std::map<int, Topic> topics_;
  std::vector<Topic*> by_id_;  // msg_id -> its entry in topics_ (nullptr: not subscribed)
  plugin::StreamIds<std::tuple<std::string, int, int>> streams_;
  std::int64_t last_combined_mag_t_ = -1;
  std::uint64_t dropouts_ = 0, dropout_ms_ = 0, unknown_ids_ = 0;
};

bool probe(std::span<const std::byte> head) {
  return head.size() >= 7 && std::memcmp(head.data(), kMagic, 7) == 0;
}

std::unique_ptr<Reader> create(SampleSink& sink, const ReaderOptions& o) { return std::make_unique<UlogReader>(sink, o); }

}  // namespace

void set_ulog_packed_decode_for_tests(bool on) { g_packed.store(on); }

void register_ulog(Registry& registry) {
  registry.add_reader(ReaderInfo{"ulog", "PX4 ULog (.ulg)", &probe, &create});
}

}  // namespace imucal
