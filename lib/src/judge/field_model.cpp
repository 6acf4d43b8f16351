// The expected field (GeographicLib's MagneticModel on the chosen WMM file) and normal gravity.

#include "imucal/field_model.hpp"
#include "imucal/gps_time.hpp"

#include <fmt/format.h>
#include <GeographicLib/MagneticModel.hpp>
#include <GeographicLib/NormalGravity.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>

namespace imucal {

namespace {

bool leap(int y) { return (y % 4 == 0 && y % 100 != 0) || y % 400 == 0; }

// Loading WMMHR reads 150 kB of coefficients: each file is read once per process.
std::shared_ptr<const GeographicLib::MagneticModel> load_model(const std::string& name, const std::string& dir) {
  static std::mutex mu;
  static std::map<std::string, std::shared_ptr<const GeographicLib::MagneticModel>> cache;
  const std::lock_guard<std::mutex> lock(mu);
  auto& m = cache[dir + "/" + name];
  if (!m) m = std::make_shared<const GeographicLib::MagneticModel>(name, dir);
  return m;
}

Expected<void> check_position(const GeoPosition& where) {
  if (!(where.lat_deg >= -90 && where.lat_deg <= 90))
    return make_error(ErrorCode::kInvalidArgument, "latitude " + std::to_string(where.lat_deg) + " is outside -90..90 degrees");
  if (!(where.lon_deg >= -180 && where.lon_deg <= 360))
    return make_error(ErrorCode::kInvalidArgument, "longitude " + std::to_string(where.lon_deg) + " is outside -180..360 degrees");
  if (!(where.alt_m >= -1000 && where.alt_m <= 850000))
    return make_error(ErrorCode::kInvalidArgument, "height " + std::to_string(where.alt_m) +
                                                       " m is outside the model's -1000..850000 m above WGS84");
  return {};
}

// The position with its date: year 0 is today.
GeoPosition dated(const GeoPosition& where) {
  GeoPosition w = where;
  if (w.year == 0) w.year = year_now(), w.date_source = "today";
  else if (w.date_source.empty()) w.date_source = "user";
  return w;
}

// The field of one model file at a checked, dated position.
Expected<ExpectedField> evaluate(const GeoPosition& where, const std::string& name, const std::string& dir) {
  ExpectedField f;
  f.model = name;
  f.year = where.year;
  f.date = date_of_year(f.year);
  f.date_source = where.date_source;
  f.date_reason = where.date_reason;
  try {
    const auto mag = load_model(name, dir);
    if (f.year < mag->MinTime() || f.year > mag->MaxTime()) {
      const bool beyond = f.year < 2010 || f.year > 2030;
      f.warnings.push_back(fmt::format("date {} is outside {}'s validity {:.1f}-{:.1f}: the field is extrapolated{}", f.date, name,
                                       mag->MinTime(), mag->MaxTime(), beyond ? " (the WMM epochs cover 2010.0-2030.0)" : ""));
    }
    double bx = 0, by = 0, bz = 0;
    (*mag)(f.year, where.lat_deg, where.lon_deg, where.alt_m, bx, by, bz);
    double H = 0, F = 0, D = 0, I = 0;
    GeographicLib::MagneticModel::FieldComponents(bx, by, bz, H, F, D, I);
    f.F_nT = F, f.H_nT = H, f.D_deg = D, f.I_deg = I;
    f.X_nT = by;   // north
    f.Y_nT = bx;   // east
    f.Z_nT = -bz;  // down
    double gy = 0, gz = 0;
    GeographicLib::NormalGravity::WGS84().Gravity(where.lat_deg, where.alt_m, gy, gz);
    f.g_mps2 = std::hypot(gy, gz);
  } catch (const std::exception& e) {
    return make_error(ErrorCode::kFormat, "magnetic model " + dir + "/" + name + ": " + e.what());
  }
  return f;
}

}  // namespace

std::string date_of_year(double year) {
  const int y = static_cast<int>(std::floor(year));
  const int days = leap(y) ? 366 : 365;
  int doy = std::min(days - 1, static_cast<int>(std::floor((year - y) * days)));
  static const int mdays[] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  int m = 0;
  while (m < 11) {
    const int md = mdays[m] + (m == 1 && leap(y) ? 1 : 0);
    if (doy < md) break;
    doy -= md;
    ++m;
  }
  return fmt::format("{:04d}-{:02d}-{:02d}", y, m + 1, doy + 1);
}

Expected<double> parse_year(const std::string& text) {
  int y = 0, m = 0, d = 0;
  char tail = 0;
  if (std::sscanf(text.c_str(), "%d-%d-%d%c", &y, &m, &d, &tail) == 3) {
    static const int mdays[] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
    if (m < 1 || m > 12 || d < 1 || d > mdays[m - 1] + (m == 2 && leap(y) ? 1 : 0) || y < 1900 || y > 2100)
      return make_error(ErrorCode::kInvalidArgument, "date '" + text + "' is not a valid YYYY-MM-DD");
    int doy = d - 1;
    for (int k = 0; k < m - 1; ++k) doy += mdays[k] + (k == 1 && leap(y) ? 1 : 0);
    return y + (doy + 0.5) / (leap(y) ? 366.0 : 365.0);
  }
  if (std::sscanf(text.c_str(), "%d-%d%c", &y, &m, &tail) == 2) return parse_year(text + "-15");
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() && *end == 0 && v > 1900 && v < 2100) return v;
  return make_error(ErrorCode::kInvalidArgument, "date '" + text + "' is not YYYY-MM-DD, YYYY-MM or a fractional year");
}

Expected<double> parse_model_date(const std::string& text) {
  auto y = parse_year(text);
  if (!y) return y;
  constexpr double kFirst = 2010.0, kLast = 2030.0;  // wmm2010 from, wmm2025 to (field_model_choice.cpp)
  if (*y < kFirst || *y > kLast)
    return make_error(ErrorCode::kInvalidArgument, fmt::format("date '{}' is outside the magnetic models imucal has: the WMM epochs "
                                                               "cover {} to {} (wmm2010 .. wmm2025)",
                                                               text, date_of_year(kFirst), date_of_year(kLast)));
  return y;
}

Expected<ExpectedField> expected_field(const GeoPosition& where_in, FieldModel model, const std::string& dir) {
  if (auto r = check_position(where_in); !r) return r.error();
  const GeoPosition where = dated(where_in);
  auto c = choose_field_model(where.year, model, dir);
  if (!c) return c.error();
  auto f = evaluate(where, c->epoch.name, c->dir);
  if (f) f->warnings.insert(f->warnings.begin(), c->warnings.begin(), c->warnings.end());
  return f;
}

Expected<ExpectedField> expected_field_of_model(const GeoPosition& where, const std::string& name, const std::string& dir_in) {
  if (auto r = check_position(where); !r) return r.error();
  std::string dir = dir_in;
  if (dir.empty())
    for (const std::string& d : magnetic_model_dirs())
      if (dir.empty() && std::filesystem::exists(d + "/" + name + ".wmm")) dir = d;
  if (dir.empty() || !std::filesystem::exists(dir + "/" + name + ".wmm"))
    return make_error(ErrorCode::kNotFound, "magnetic model file " + (dir.empty() ? std::string("") : dir + "/") + name +
                                                ".wmm not found (set IMUCAL_MAGNETIC_PATH to the folder that holds it)");
  return evaluate(dated(where), name, dir);
}

}  // namespace imucal
