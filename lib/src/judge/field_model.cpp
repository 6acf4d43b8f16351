#include "imucal/field_model.hpp"

#include <fmt/format.h>
#include <GeographicLib/MagneticModel.hpp>
#include <GeographicLib/NormalGravity.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <dlfcn.h>

#include <filesystem>
#include <sstream>

namespace imucal {

namespace {

bool leap(int y) { return (y % 4 == 0 && y % 100 != 0) || y % 400 == 0; }

std::string date_of(double year) {
  const int y = static_cast<int>(std::floor(year));
  const int days = leap(y) ? 366 : 365;
  int doy = static_cast<int>(std::floor((year - y) * days));
  static const int mdays[] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  int m = 0;
  while (m < 12) {
    const int md = mdays[m] + (m == 1 && leap(y) ? 1 : 0);
    if (doy < md) break;
    doy -= md;
    ++m;
  }
  return fmt::format("{:04d}-{:02d}-{:02d}", y, m + 1, doy + 1);
}

}  // namespace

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

std::string default_magnetic_dir() {
  if (const char* e = std::getenv("IMUCAL_MAGNETIC_PATH"); e != nullptr && *e) return e;
  // Installed: relative to this library (<prefix>/lib/libimucal.so -> <prefix>/share/imucal/magnetic),
  // so a prefix that was moved or unpacked elsewhere still finds its data.
  Dl_info info{};
  if (::dladdr(reinterpret_cast<void*>(&default_magnetic_dir), &info) != 0 && info.dli_fname != nullptr) {
    std::error_code ec;
    const auto lib = std::filesystem::canonical(info.dli_fname, ec);
    if (!ec) {
      const auto share = lib.parent_path().parent_path() / "share" / "imucal" / "magnetic";
      if (std::filesystem::exists(share / "wmm2025.wmm", ec)) return share.string();
    }
  }
#ifdef IMUCAL_SOURCE_MAGNETIC_DIR
  if (std::filesystem::exists(IMUCAL_SOURCE_MAGNETIC_DIR "/wmm2025.wmm")) return IMUCAL_SOURCE_MAGNETIC_DIR;
#endif
#ifdef IMUCAL_INSTALL_MAGNETIC_DIR
  return IMUCAL_INSTALL_MAGNETIC_DIR;
#else
  return "data/magnetic";
#endif
}

Expected<ExpectedField> expected_field(const GeoPosition& where, const std::string& dir_in, const std::string& name) {
  if (!(where.lat_deg >= -90 && where.lat_deg <= 90))
    return make_error(ErrorCode::kInvalidArgument, "latitude " + std::to_string(where.lat_deg) + " is outside -90..90 degrees");
  if (!(where.lon_deg >= -180 && where.lon_deg <= 360))
    return make_error(ErrorCode::kInvalidArgument, "longitude " + std::to_string(where.lon_deg) + " is outside -180..360 degrees");
  if (!(where.alt_m >= -1000 && where.alt_m <= 850000))
    return make_error(ErrorCode::kInvalidArgument, "height " + std::to_string(where.alt_m) +
                                                       " m is outside the model's -1000..850000 m above WGS84");
  ExpectedField f;
  f.model = name;
  double year = where.year;
  if (year == 0) {
    const std::time_t now = std::time(nullptr);
    std::tm tm{};
    gmtime_r(&now, &tm);
    year = 1900 + tm.tm_year + (tm.tm_yday + 0.5) / (leap(1900 + tm.tm_year) ? 366.0 : 365.0);
  }
  f.year = year;
  f.date = date_of(year);
  const std::string dir = dir_in.empty() ? default_magnetic_dir() : dir_in;
  if (!std::filesystem::exists(dir + "/" + name + ".wmm")) {
    return make_error(ErrorCode::kNotFound, "magnetic model file " + dir + "/" + name +
                                                ".wmm not found (set IMUCAL_MAGNETIC_PATH to the folder that holds it)");
  }
  try {
    const GeographicLib::MagneticModel mag(name, dir);
    if (year < mag.MinTime() || year > mag.MaxTime()) {
      f.warnings.push_back(fmt::format("date {} is outside {}'s validity {:.1f}-{:.1f}: the field is extrapolated", f.date, name,
                                       mag.MinTime(), mag.MaxTime()));
    }
    double bx = 0, by = 0, bz = 0;
    mag(year, where.lat_deg, where.lon_deg, where.alt_m, bx, by, bz);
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

Expected<void> convert_wmm_cof(const std::string& text, const std::string& name, std::string* wmm, std::string* cof) {
  std::istringstream in(text);
  std::string line;
  if (!std::getline(in, line)) return make_error(ErrorCode::kFormat, "WMM.COF: empty");
  double epoch = 0;
  char model[64] = {}, release[32] = {};
  if (std::sscanf(line.c_str(), "%lf %63s %31s", &epoch, model, release) != 3 || epoch < 1900)
    return make_error(ErrorCode::kFormat, "WMM.COF line 1: expected 'epoch name release-date', got \"" + line + "\"");
  constexpr int N = 12;
  double g[N + 1][N + 1] = {}, h[N + 1][N + 1] = {}, gd[N + 1][N + 1] = {}, hd[N + 1][N + 1] = {};
  bool seen[N + 1][N + 1] = {};
  int line_no = 1, rows = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.rfind("9999", 0) == 0) break;
    int n = 0, m = 0;
    double a = 0, b = 0, c = 0, d = 0;
    if (std::sscanf(line.c_str(), "%d %d %lf %lf %lf %lf", &n, &m, &a, &b, &c, &d) != 6 || n < 1 || n > N || m < 0 || m > n)
      return make_error(ErrorCode::kFormat, "WMM.COF line " + std::to_string(line_no) + ": expected 'n m g h gdot hdot'");
    g[n][m] = a, h[n][m] = b, gd[n][m] = c, hd[n][m] = d;
    seen[n][m] = true;
    ++rows;
  }
  if (rows != (N + 1) * (N + 2) / 2 - 1)
    return make_error(ErrorCode::kFormat, "WMM.COF: expected 90 coefficient rows, got " + std::to_string(rows));
  // Release date MM/DD/YYYY → YYYY-MM-DD.
  int rm = 0, rd = 0, ry = 0;
  std::string rel = release;
  if (std::sscanf(release, "%d/%d/%d", &rm, &rd, &ry) == 3) {
    rel = fmt::format("{:04d}-{:02d}-{:02d}", ry, rm, rd);
  }
  std::string id = name;
  for (char& ch : id) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
  id = (id + "AAAAAAAA").substr(0, 7) + "A";  // exactly 8 characters
  *wmm = fmt::format("WMMF-2\n# Converted by imucal from NOAA's {} coefficient file (public domain).\n"
                     "Name {}\nDescription World Magnetic Model {}\nReleaseDate {}\nRadius 6371200\nNumModels 1\n"
                     "NumConstants 0\nEpoch {:g}\nDeltaEpoch 1\nMinTime {:g}\nMaxTime {:g}\nMinHeight -1000\n"
                     "MaxHeight 850000\nNormalization schmidt\nByteOrder little\nType linear\nID {}\n",
                     static_cast<const char*>(model), name, static_cast<int>(epoch), rel, epoch, epoch, epoch + 5, id);
  cof->clear();
  cof->append(id);
  auto put_i32 = [&](std::int32_t v) { cof->append(reinterpret_cast<const char*>(&v), 4); };
  auto put_d = [&](double v) { cof->append(reinterpret_cast<const char*>(&v), 8); };
  for (int set = 0; set < 2; ++set) {
    const auto& C = set == 0 ? g : gd;
    const auto& S = set == 0 ? h : hd;
    put_i32(N);
    put_i32(N);
    for (int m = 0; m <= N; ++m)
      for (int n = m; n <= N; ++n) put_d(n == 0 ? 0.0 : C[n][m]);
    for (int m = 1; m <= N; ++m)
      for (int n = m; n <= N; ++n) put_d(S[n][m]);
  }
  (void)seen;
  return {};
}

}  // namespace imucal
