// Stage position and date: where the input was recorded (options, else the log's GPS), the
// expected field and local gravity there, and so the targets of the fits.

#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "detail/robust_stats.hpp"
#include "imucal/pipeline.hpp"

namespace imucal::stages {

namespace {

// The median fix of the log's GPS (3D fixes where there are any), robust to jumps; nullopt
// (with a warning) when the fixes give no usable position.
std::optional<GeoPosition> position_from_fixes(const std::vector<GeoFix>& fixes, double year, std::vector<std::string>* warnings) {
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
  p.year = year;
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

}  // namespace

Expected<void> position_and_date(PipelineRun& run) {
  PipelineOptions& o = run.options;
  InputResult& r = run.result;
  std::optional<GeoPosition> where = o.position;
  if (!where && !run.recording.fixes.empty()) where = position_from_fixes(run.recording.fixes, o.position_year, &r.warnings);
  if (!where) {
    if (o.position_year != 0) r.warnings.push_back("--date is unused: no --lat/--lon and no GPS fix in this input, so no WMM");
    return {};
  }
  auto f = expected_field(*where);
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
