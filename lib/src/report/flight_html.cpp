// The report's flight figures and the compass check (issue 14 items 4 and 6).

#include "report/flight_html.hpp"

#include <cmath>
#include <fmt/format.h>

#include "imucal/pipeline.hpp"
#include "report/svg_plot.hpp"

namespace imucal::detail {

namespace {

std::string fig_id(const std::string& name, const char* what, int* n) { return name + "-" + what + "-" + std::to_string(++*n); }

std::vector<double> mgauss(const std::vector<double>& g) {
  std::vector<double> out(g.size());
  for (std::size_t i = 0; i < g.size(); ++i) out[i] = 1e3 * g[i];
  return out;
}

std::string who(SensorId id) { return id.instance < 0 ? std::string("WMM") : sensor_name(id); }

}  // namespace

std::string flight_figures_html(const SensorResult& s, const std::string& name, int* fig) {
  std::string o;
  if (s.heading) {
    const HeadingReport& h = *s.heading;
    o += fmt::format("<p class=\"heading\">Heading against the log's yaw (tilt-compensated with the log's roll and pitch, declination "
                     "{:.2f}&deg;): mean {:+.2f}&deg;, RMS {:.2f}&deg; {} &rarr; mean {:+.2f}&deg;, RMS {:.2f}&deg; with the new "
                     "calibration, over {} samples.</p>\n",
                     h.declination_deg, h.before.mean_deg, h.before.rms_deg,
                     h.before_source == "log" ? "with the log's calibration" : "raw (the log applied none)", h.after.mean_deg, h.after.rms_deg,
                     h.after.n);
  }
  if (!s.plot) return o;
  const PlotData& p = *s.plot;
  if (!p.flight_t_s.empty()) {
    SvgPlot plot(name + ": field residual along the flight, |field - WMM vector in the body frame|", "time (s)", "residual (mGauss)");
    plot.line(p.flight_t_s, mgauss(p.flight_res_before), "as logged (the log's calibration)", "#c0392b");
    plot.line(p.flight_t_s, mgauss(p.flight_res_after), "new calibration", "#2471a3");
    o += "<figure>" + plot.render(fig_id(name, "flight-residual", fig)) + "</figure>\n";
  }
  if (!p.heading_t_s.empty() && p.heading_after_deg.size() == p.heading_t_s.size() && p.heading_log_deg.size() == p.heading_t_s.size()) {
    // The difference, not the two headings: they wrap at 360 and differ by a few degrees.
    auto minus_yaw = [&](const std::vector<double>& h) {
      std::vector<double> d(h.size());
      for (std::size_t i = 0; i < h.size(); ++i) d[i] = std::remainder(h[i] - p.heading_log_deg[i], 360.0);
      return d;
    };
    SvgPlot plot(name + ": compass heading (tilt-compensated, true north) minus the log's yaw", "time (s)", "heading - yaw (deg)");
    if (p.heading_before_deg.size() == p.heading_t_s.size()) plot.line(p.heading_t_s, minus_yaw(p.heading_before_deg), "as logged", "#c0392b");
    plot.line(p.heading_t_s, minus_yaw(p.heading_after_deg), "new calibration", "#2471a3");
    plot.hline(0, "", "#555555");
    o += "<figure>" + plot.render(fig_id(name, "heading", fig)) + "</figure>\n";
  }
  if (!p.interference_current_a.empty() && s.flight) {
    const bool throttle = s.flight->interference_source == "throttle";
    SvgPlot plot(name + ": interference against " + (throttle ? "throttle" : "battery current") +
                     " (field error along the fitted direction, without the interference term)",
                 throttle ? "throttle (0-1)" : "current (A)", "error (mGauss)");
    plot.points(p.interference_current_a, mgauss(p.interference_error_gauss), "measured", "#7f8c8d");
    double lo = 1e300, hi = -1e300;
    for (double a : p.interference_current_a) lo = std::min(lo, a), hi = std::max(hi, a);
    const double k = 1e3 * s.flight->per_unit.norm();
    plot.line({lo, hi}, {k * lo, k * hi}, fmt::format("fitted, {:.3f} mGauss/{}", k, throttle ? "throttle" : "A"), "#2471a3");
    o += "<figure>" + plot.render(fig_id(name, "interference", fig)) + "</figure>\n";
  }
  return o;
}

std::string compasses_section(const InputResult& r) {
  if (!r.compasses) return {};
  const CompassReport& c = *r.compasses;
  std::string o = "<h2>Compasses</h2>\n<p>ArduPilot's consistency check on the calibrated fields, sample by sample: angle between the "
                  "vectors at most " +
                  fmt::format("{:.0f}", c.thresholds.max_xyz_angle_deg) + "&deg;, in the XY plane at most " +
                  fmt::format("{:.0f}", c.thresholds.max_xy_angle_deg) + "&deg;, XY difference at most " +
                  fmt::format("{:.0f}", 1e3 * c.thresholds.max_xy_length_diff_gauss) + " mGauss. Reference: " +
                  (c.reference == "wmm" ? std::string("the WMM vector turned into the body frame by the log's attitude") : xml_escape(c.reference)) +
                  ".</p>\n<table class=\"compasses\"><tr><th class=\"l\">pair</th><th>angle median / 95 % (&deg;)</th><th>XY angle median / 95 % "
                  "(&deg;)</th><th>XY difference median / 95 % (mG)</th><th>over a limit</th><th class=\"l\">result</th></tr>\n";
  auto row = [&](const CompassComparison& p) {
    o += fmt::format("<tr><td class=\"l\">{} / {}</td><td>{:.1f} / {:.1f}</td><td>{:.1f} / {:.1f}</td><td>{:.0f} / {:.0f}</td><td>{:.1f} %</td>"
                     "<td class=\"l\">{}</td></tr>\n",
                     who(p.a), who(p.b), p.xyz_angle_deg.median, p.xyz_angle_deg.p95, p.xy_angle_deg.median, p.xy_angle_deg.p95,
                     1e3 * p.xy_length_diff_gauss.median, 1e3 * p.xy_length_diff_gauss.p95, 100 * p.fail_fraction,
                     p.consistent ? "consistent" : "<b>inconsistent</b>");
  };
  for (const CompassComparison& p : c.pairs) row(p);
  for (const CompassComparison& p : c.vs_reference) row(p);
  o += "</table>\n<table class=\"compasses\"><tr><th class=\"l\">compass</th><th class=\"l\">trusted</th><th>priority</th><th>RMS against "
       "the reference (mG)</th><th class=\"l\">rotation</th><th class=\"l\">why</th></tr>\n";
  for (std::size_t i = 0; i < c.ranking.size(); ++i) {
    const CompassRank& k = c.ranking[i];
    const RotationCheck* rc = i < c.rotations.size() ? &c.rotations[i] : nullptr;
    std::string rot = "-";
    if (rc && rc->samples) rot = rc->wrong ? "<b>wrong</b>: " + xml_escape(rc->suggestion) : rc->best_relative_id == 0 ? "as mounted fits best" : "as mounted is as good as any";
    o += fmt::format("<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{}</td><td>{:.1f}</td><td class=\"l\">{}</td><td class=\"l\">{}</td></tr>\n",
                     sensor_name(k.id), !k.judged ? "no verdict" : k.trusted ? "yes" : "<b>no</b>", k.priority ? std::to_string(k.priority) : "-", 1e3 * k.quality_gauss,
                     rot, xml_escape(k.why));
  }
  o += "</table>\n";
  if (!c.suggestions.empty()) {
    o += "<p>Suggested parameters:</p><pre class=\"suggest\">";
    for (const std::string& s : c.suggestions) o += xml_escape(s) + "\n";
    o += "</pre>\n";
  }
  for (const std::string& n : c.notes) o += "<p>" + xml_escape(n) + "</p>\n";
  return o;
}

}  // namespace imucal::detail
