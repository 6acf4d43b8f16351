// Stage position and date: where the input was recorded (options, else the log's GPS), when
// (--date, else the GPS time, else today), the expected field of that date's WMM epoch and the
// local gravity there, and so the targets of the fits.

#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "detail/robust_stats.hpp"
#include "imucal/gps_time.hpp"
#include "imucal/pipeline.hpp"

namespace imucal::stages {

namespace {

// The median fix of the log's GPS (3D fixes where there are any), robust to jumps; nullopt
// (with a warning) when the fixes give no usable position.
std::optional<GeoPosition> position_from_fixes(const std::vector<GeoFix>& fixes, std::vector<std::string>* warnings) {
  std::vector<GeoFix> fx;
  for (const GeoFix& g : fixes)
    if (g.fix_type >= 3) fx.push_back(g);
  if (fx.empty()) fx = fixes;
  auto med = [&](double GeoFix::*m) {
    std::vector<double> v;
    for (const GeoFix& g : fx) v.push_back(g.*m);
    return detail::median_inplace(v);
  };
  GeoPosition p;
  p.lat_deg = med(&GeoFix::lat_deg);
  p.lon_deg = med(&GeoFix::lon_deg);
  p.alt_m = med(&GeoFix::alt_m);
  p.source = "gps:" + fx.front().source;
  std::size_t far = 0;
  for (const GeoFix& g : fx) {
    const double dn = (g.lat_deg - p.lat_deg) * 111320.0, de = (g.lon_deg - p.lon_deg) * 111320.0 * std::cos(p.lat_deg * M_PI / 180);
    far += std::hypot(dn, de) > 1000 ? 1 : 0;
  }
  if (far > 0) warnings->push_back(fmt::format("GPS jumps: {} of {} fixes lie more than 1 km from the median; the median is used", far, fx.size()));
  if (std::abs(p.lat_deg) <= 90 && std::abs(p.lon_deg) <= 360 && !(p.lat_deg == 0 && p.lon_deg == 0) && p.alt_m > -1000 && p.alt_m < 850000)
    return p;
  warnings->push_back("GPS fixes give no usable position; no WMM");
  return std::nullopt;
}

// The median UTC time the receivers gave (3D fixes where there are any), as a fractional year;
// nullopt when no fix carries a plausible time.
std::optional<std::pair<double, std::string>> date_from_fixes(const std::vector<GeoFix>& fixes, std::vector<std::string>* warnings,
                                                              std::string* rejected) {
  std::vector<double> t;
  std::string source;
  for (int min_fix : {3, 0}) {
    for (const GeoFix& g : fixes)
      if (g.utc_us > 0 && g.fix_type >= min_fix) {
        t.push_back(static_cast<double>(g.utc_us));
        if (source.empty()) source = g.source;  // the first, as for the position
      }
    if (!t.empty()) break;
  }
  if (t.empty()) return std::nullopt;
  const double year = year_from_utc_us(static_cast<std::int64_t>(detail::median_inplace(t)));
  if (year >= 2000 && year <= 2100) return std::pair{year, "gps:" + source};
  *rejected = fmt::format("the log's GPS time, {}, was rejected: outside 2000..2100, so not a real date (a receiver without "
                          "time, or a week-number rollover)", date_of_year(year));
  warnings->push_back(fmt::format("the GPS time gives the date {}, not a plausible one; today is used", date_of_year(year)));
  return std::nullopt;
}

// The date of the recording: --date wins (said when the log's GPS time disagrees), then the
// GPS time, then today (year 0).
void date_the_position(const PipelineRun& run, GeoPosition* where, std::vector<std::string>* warnings) {
  const double given = where->year != 0 ? where->year : run.options.position_year;
  std::string rejected;
  auto gps = date_from_fixes(run.recording.fixes, warnings, &rejected);
  if (given != 0) {
    where->year = given, where->date_source = "user";
    if (gps && std::abs(gps->first - given) > 1.0 / 365)
      warnings->push_back(fmt::format("--date {} is used, not the log's GPS date {}", date_of_year(given), date_of_year(gps->first)));
  } else if (gps) {
    where->year = gps->first, where->date_source = gps->second;
  } else {
    where->year = 0, where->date_source.clear();  // today
    // tlog: the fixes are dated by the vehicle's SYSTEM_TIME only; the records' host timestamps
    // say when a ground station received them (a replayed or copied log keeps its first host's).
    if (!rejected.empty()) where->date_reason = rejected;
    else if (run.recording.format == "tlog")
      where->date_reason = "the log has no vehicle time (no SYSTEM_TIME with a UTC date), and its records' host timestamps are not the vehicle's";
  }
}

}  // namespace

Expected<void> position_and_date(PipelineRun& run) {
  PipelineOptions& o = run.options;
  InputResult& r = run.result;
  std::optional<GeoPosition> where = o.position;
  if (!where && !run.recording.fixes.empty()) where = position_from_fixes(run.recording.fixes, &r.warnings);
  if (!where) {
    if (o.position_year != 0) r.warnings.push_back("--date is unused: no --lat/--lon and no GPS fix in this input, so no WMM");
    return {};
  }
  date_the_position(run, &*where, &r.warnings);
  auto f = expected_field(*where, o.field_model);
  if (!f) return f.error();
  r.position = where;
  r.field = *f;
  for (const auto& w : f->warnings) r.warnings.push_back("field: " + w);
  if (!o.gravity_given) {
    o.accel.gravity_mps2 = f->g_mps2;
    o.accel.target_source = "normal_gravity";
  }
  if (!o.field_given) {
    o.mag.field_gauss = f->F_gauss();
    o.mag.target_source = f->model;
  }
  return {};
}

}  // namespace imucal::stages
