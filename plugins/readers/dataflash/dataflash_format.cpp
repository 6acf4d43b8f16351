// FMT messages: the column layout, the family of the type and its columns by role.

#include "plugins/readers/dataflash/dataflash_format.hpp"

#include <cctype>
#include <cstdlib>

namespace imucal::dataflash {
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

std::string cstr(const std::uint8_t* p, std::size_t n) {
  std::size_t k = 0;
  while (k < n && p[k] != 0) ++k;
  return std::string(reinterpret_cast<const char*>(p), k);
}

// "IMU", "IMU2": the base name alone or followed by a digit.
bool numbered(const std::string& n, std::string_view base) {
  return n.rfind(base, 0) == 0 && (n.size() == base.size() || std::isdigit(static_cast<unsigned char>(n[base.size()])));
}

std::string_view flight_source(const std::string& n) {
  for (std::string_view k : {"ATT", "BAT", "CURR", "AHR2", "CTUN", "EKF1", "NKF1", "XKF1", "NKQ", "XKQ", "NKQ1", "XKQ1", "RCOU"})
    if (n == k) return k;
  return {};
}

std::array<Field, 3> xyz(const Format& f, const std::string& pre) {
  return {f.col(pre + "X"), f.col(pre + "Y"), f.col(pre + "Z")};
}

Field first_of(const Format& f, std::initializer_list<std::string_view> names) {
  for (std::string_view n : names)
    if (Field c = f.col(n); c.present()) return c;
  return {};
}

void resolve(Format* f) {
  const std::string& n = f->name;
  Roles& r = f->r;
  r.time_us = f->col("TimeUS");
  r.time_ms = f->col("TimeMS");
  r.inst = f->col("I");
  auto digit_instance = [&](std::string_view base) {
    f->name_instance = n.size() > base.size() ? std::atoi(n.c_str() + base.size()) - 1 : 0;
  };
  if (n == "PARM") {
    f->family = Family::kParm;
    r.name = f->col("Name"), r.param_value = f->col("Value");
  } else if (n == "MSG") {
    f->family = Family::kMsg;
    r.text = f->col("Message");
  } else if (numbered(n, "IMU")) {
    f->family = Family::kImu;
    digit_instance("IMU");
    r.v1 = xyz(*f, "Acc"), r.v2 = xyz(*f, "Gyr");
    r.temp = first_of(*f, {"T", "Temp"});
  } else if (numbered(n, "BARO")) {
    f->family = Family::kBaro;
    digit_instance("BARO");
    r.press = f->col("Press"), r.temp = f->col("Temp");
  } else if (n == "ACC" || n == "GYR") {
    f->family = Family::kAccGyr;
    r.v1 = xyz(*f, n == "ACC" ? "Acc" : "Gyr");
    r.sample_us = f->col("SampleUS");
    f->is_acc = n == "ACC";
  } else if (numbered(n, "MAG")) {
    f->family = Family::kMag;
    digit_instance("MAG");
    r.v1 = xyz(*f, "Mag"), r.v2 = xyz(*f, "Ofs");
    r.v3 = {f->col("MOX"), f->col("MOY"), f->col("MOZ")};
    r.v4 = xyz(*f, "MOfs");
  } else if (!flight_source(n).empty()) {
    f->family = Family::kFlight;
    f->source = flight_source(n);
    const std::string_view s = f->source;
    if (s == "ATT" || s == "AHR2" || s == "XKF1" || s == "NKF1" || s == "EKF1") f->flight = Flight::kEuler;
    else if (s.find('Q') != std::string_view::npos) f->flight = Flight::kQuaternion;
    else if (s == "RCOU") f->flight = Flight::kRcou;
    else if (s == "CTUN") f->flight = Flight::kCtun;
    else f->flight = Flight::kCurrent;
    r.core = f->col("C");
    r.roll = f->col("Roll"), r.pitch = f->col("Pitch"), r.yaw = f->col("Yaw");
    r.q = {f->col("Q1"), f->col("Q2"), f->col("Q3"), f->col("Q4")};
    r.throttle = first_of(*f, {"ThO", "ThrOut"});
    r.curr = f->col("Curr");
    r.battery = first_of(*f, {"Inst", "Instance", "I"});
  } else if (n == "GPS" || n == "GPS2") {
    f->family = Family::kGps;
    r.gwk = f->col("GWk"), r.gms = f->col("GMS"), r.week = f->col("Week"), r.time_ms_gps = f->col("TimeMS");
    r.boot_ms = f->col("T");
    r.lat = f->col("Lat"), r.lng = f->col("Lng"), r.alt = f->col("Alt"), r.status = f->col("Status");
  }
}

}  // namespace

bool parse_format(const std::uint8_t* p, std::uint8_t* type, Format* out) {
  Format f;
  *type = p[0];
  f.length = p[1];
  f.name = cstr(p + 2, 4);
  const std::string format = cstr(p + 6, 16);
  const std::string labels = cstr(p + 22, 64);
  int off = 0;
  std::size_t lp = 0;
  for (char c : format) {
    const int sz = char_size(c);
    if (sz < 0) return false;  // unknown format character: cannot decode this type
    // More format characters than labels (a damaged FMT): the extra columns go unnamed.
    std::string label;
    if (lp <= labels.size()) {
      std::size_t comma = labels.find(',', lp);
      if (comma == std::string::npos) comma = labels.size();
      label = labels.substr(lp, comma - lp);
      lp = comma + 1;
    }
    f.cols.emplace_back(label, Field{off, c});
    off += sz;
  }
  if (off + 3 != f.length) return false;  // inconsistent FMT: ignore the type
  resolve(&f);
  *out = std::move(f);
  return true;
}

}  // namespace imucal::dataflash
