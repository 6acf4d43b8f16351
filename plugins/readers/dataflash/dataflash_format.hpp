#pragma once
// A DataFlash message type as its FMT message defines it: the columns, and the ones the reader
// uses resolved once, so decoding a message is a few loads, not a search by name.

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

namespace imucal::dataflash {

/// One column's place in the payload (after the 3 header bytes) and its format character.
struct Field {
  int offset = -1;
  char type = 0;
  bool present() const { return offset >= 0; }
};

inline double half_to_double(std::uint16_t h) {
  const int e = (h >> 10) & 0x1F, m = h & 0x3FF;
  const double s = (h & 0x8000) ? -1 : 1;
  if (e == 0) return s * std::ldexp(m, -24);
  if (e == 31) return m ? NAN : s * INFINITY;
  return s * std::ldexp(m + 1024, e - 25);
}

/// The column's value as a double (legacy scaled types scaled); NaN when absent.
inline double value(const Field& c, const std::uint8_t* payload) {
  if (!c.present()) return NAN;
  const std::uint8_t* q = payload + c.offset;
  auto rd = [q](auto v) {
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
    case 'c': return rd(std::int16_t{}) * 0.01;
    case 'C': return rd(std::uint16_t{}) * 0.01;
    case 'e': return rd(std::int32_t{}) * 0.01;
    case 'E': return rd(std::uint32_t{}) * 0.01;
    case 'L': return rd(std::int32_t{}) * 1e-7;
    default: return NAN;
  }
}

/// The message families the reader decodes.
enum class Family : std::uint8_t { kOther, kParm, kMsg, kImu, kBaro, kAccGyr, kMag, kFlight, kGps };

/// What a flight-family message gives: Euler angles (ATT, AHR2, XKF1, NKF1, EKF1), a quaternion
/// (XKQ, NKQ), the motors' PWM (RCOU), the throttle (CTUN) or the battery current (BAT, CURR).
enum class Flight : std::uint8_t { kNone, kEuler, kQuaternion, kRcou, kCtun, kCurrent };

/// Columns by role; which ones a family uses is in the reader.
struct Roles {
  Field time_us, time_ms, inst;
  std::array<Field, 3> v1{}, v2{}, v3{}, v4{};  // IMU: acc, gyr; ACC/GYR: value; MAG: mag, ofs, MO, MOfs
  Field temp, press, sample_us;
  Field name, text;                              // PARM Name / MSG Message
  Field param_value;
  Field core, roll, pitch, yaw;
  std::array<Field, 4> q{};
  Field throttle, curr, battery;
  Field gwk, gms, week, time_ms_gps, boot_ms, lat, lng, alt, status;
};

struct Format {
  std::string name;
  int length = 0;  // whole message, including the 3 header bytes
  std::vector<std::pair<std::string, Field>> cols;
  Family family = Family::kOther;
  int name_instance = 0;  // the digit in IMU2/MAG3, less one (0 without)
  std::string_view source;  // flight family: the name as a literal (AttitudeSample keeps a view)
  Flight flight = Flight::kNone;  // flight family: what it gives (resolved once, not per message)
  bool is_acc = false;            // ACC (else GYR) in the ACC/GYR family
  Roles r;

  Field col(std::string_view n) const {
    for (const auto& [k, f] : cols)
      if (k == n) return f;
    return {};
  }
};

/// The type a FMT payload (86 bytes after the header) defines; false when the FMT cannot be
/// decoded (unknown format character, lengths that disagree).
bool parse_format(const std::uint8_t* payload, std::uint8_t* type, Format* out);

}  // namespace imucal::dataflash
