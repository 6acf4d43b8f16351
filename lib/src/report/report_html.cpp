// The HTML report: one self-contained page per input with the course's figures as inline SVG.
#include <cmath>
#include <fmt/format.h>
#include <map>

#include "imucal/input_result.hpp"
#include "imucal/report_html.hpp"
#include "imucal/calibrate.hpp"
#include "imucal/orientation.hpp"
#include "imucal/registry.hpp"
#include "report/svg_plot.hpp"
#include "report/flight_html.hpp"
#include "report/thermal_html.hpp"

namespace imucal {

namespace {

const char* kColors[3] = {"#1f77b4", "#d62728", "#2ca02c"};

const char* kStyle = R"(<style>
body{font-family:sans-serif;margin:1.5em auto;max-width:900px;color:#222;line-height:1.35}
h1{font-size:1.5em}h2{font-size:1.25em;border-bottom:1px solid #ccc;margin-top:1.6em}h3{font-size:1.05em}
table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #bbb;padding:2px 8px;text-align:right;font-size:.9em}
th{background:#eee}td.l,th.l{text-align:left}.fail{color:#b00;font-weight:bold}.pass{color:#070}
svg.plot{max-width:100%;height:auto;margin:.4em 0;font-size:11px}svg .frame{fill:none;stroke:#444}
svg .grid{stroke:#ddd;stroke-width:.6}svg .tick{fill:#333;font-size:10px}svg .axis-label{font-size:12px;fill:#111}
svg .plot-title{font-size:13px;font-weight:bold}svg .legend{font-size:11px}
@media print{body{max-width:none}h2{page-break-before:auto}svg.plot{page-break-inside:avoid}}
</style>)";

// The raw stream with the holds found (shaded) and refused (grey), and the feature points.
std::string raw_stream_figure(const PlotData& p, SensorKind kind, const std::string& raw_unit, const std::vector<PointReport>& points,
                              const std::string& id) {
  const bool holds = !p.still_s.empty() || !p.rejected_s.empty();
  SvgPlot plot(std::string(kind == SensorKind::kAccel ? "Accelerometer" : "Magnetometer") + " raw stream" +
                   (holds ? ", holds shaded" : "") + (points.empty() ? "" : ", feature points marked"),
               "time (s)", "raw reading (" + raw_unit + ")");
  plot.bands(p.still_s, p.still_s.empty() ? "" : "hold", "#ff9900");
  plot.bands(p.rejected_s, p.rejected_s.empty() ? "" : "refused as a hold", "#777777");
  const char* ax = "xyz";
  for (int a = 0; a < 3; ++a) {
    std::vector<double> y;
    for (const Vec3& v : p.raw) y.push_back(v(a));
    plot.line(p.t_s, y, std::string(1, ax[a]), kColors[a]);
  }
  for (int a = 0; a < 3 && !points.empty(); ++a) {
    std::vector<double> x, y;
    for (const PointReport& pr : points) {
      x.push_back(0.5e-6 * static_cast<double>(pr.point.t_begin_us + pr.point.t_end_us - 2 * p.t0_us));
      y.push_back(pr.point.mean(a));
    }
    plot.points(x, y, a == 0 ? "feature points" : "", kColors[a]);
  }
  return plot.render(id);
}

std::string residual_figure(const SensorResult& s, const std::string& id) {
  const std::string unit = s.target.unit;
  if (!s.points.empty()) {
    SvgPlot plot("f = |c| - target per feature point, before and after calibration", "feature point",
                 "|c| - target (" + unit + ")");
    plot.set_x_integer(true);
    std::vector<double> x, b, a, ap;
    for (std::size_t i = 0; i < s.points.size(); ++i) {
      x.push_back(static_cast<double>(i + 1));
      b.push_back(s.points[i].residual_before);
      a.push_back(s.points[i].residual_after);
      ap.push_back(s.points[i].residual_autopilot);
    }
    plot.points(x, b, "uncalibrated", kColors[1]);
    plot.points(x, a, "calibrated", kColors[2]);
    if (s.autopilot) plot.points(x, ap, "autopilot's calibration", kColors[0]);
    plot.hline(0, "", "#888");
    return plot.render(id);
  }
  const PlotData& p = *s.plot;
  SvgPlot plot("f = |c| - target per sample, before and after calibration", "time (s)", "|c| - target (" + unit + ")");
  plot.line(p.res_t_s, p.res_before, "uncalibrated", kColors[1]);
  if (!p.res_autopilot.empty()) plot.line(p.res_t_s, p.res_autopilot, "autopilot's calibration", kColors[0]);
  plot.line(p.res_t_s, p.res_after, "calibrated", kColors[2]);
  plot.hline(0, "", "#888");
  return plot.render(id);
}

// How far each iteration's cost is above the final one, relative: on a log axis when that
// spans decades (the first step is often huge, the last ones tiny), else on a linear one that
// the plot zooms into, so that the change is always visible.
std::string cost_figure(const SensorResult& s, const std::string& id) {
  const std::vector<double>& c = s.summary.cost_history;
  const double last = c.empty() ? 0 : c.back();
  std::vector<double> x, ex;
  double lo = INFINITY, hi = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    x.push_back(static_cast<double>(i));
    ex.push_back(last > 0 ? (c[i] - last) / last : c[i]);
    if (ex.back() > 0) lo = std::min(lo, ex.back()), hi = std::max(hi, ex.back());
  }
  const bool log = hi > 0 && hi / lo > 100;
  SvgPlot plot("Objective against iterations (" + s.calibration.solver + "): final cost " + fmt::format("{:.6g}", last) +
                   (log ? ", log axis (the final iteration is 0 and not drawn)" : ""),
               "iteration", last > 0 ? "(cost - final) / final" : "cost");
  plot.set_x_integer(true);
  if (log) {
    std::vector<double> lx, ly;
    for (std::size_t i = 0; i < ex.size(); ++i)
      if (ex[i] > 0) lx.push_back(x[i]), ly.push_back(ex[i]);
    plot.set_y_log(true);
    plot.line(lx, ly, "", kColors[0]);
    plot.points(lx, ly, "relative excess cost", kColors[0]);
  } else {
    plot.line(x, ex, "", kColors[0]);
    plot.points(x, ex, "relative excess cost", kColors[0]);
  }
  return plot.render(id);
}

std::string pitch_figure(const SensorResult& s, const std::string& id) {
  const bool g1 = s.plot && s.plot->pitch_g1_deg.size() == s.points.size() && !s.points.empty();
  SvgPlot plot(g1 ? "Pitch and roll per feature point: target g and target 1 (the analysis experiment)"
                  : "Pitch and roll per feature point",
               "feature point", "angle (deg)");
  plot.set_x_integer(true);
  std::vector<double> x, pi, ro;
  for (std::size_t i = 0; i < s.points.size(); ++i) {
    x.push_back(static_cast<double>(i + 1));
    pi.push_back(s.points[i].pitch_deg);
    ro.push_back(s.points[i].roll_deg);
  }
  plot.points(x, pi, "pitch, g = " + fmt::format("{:.5g}", s.target.value), kColors[0]);
  plot.points(x, ro, "roll, g = " + fmt::format("{:.5g}", s.target.value), kColors[1]);
  if (g1) {
    std::vector<double> xs;
    for (double v : x) xs.push_back(v + 0.2);
    plot.points(xs, s.plot->pitch_g1_deg, "pitch, g = 1", "#9467bd");
    plot.points(xs, s.plot->roll_g1_deg, "roll, g = 1", "#ff7f0e");
  }
  return plot.render(id);
}

// Two hemispheres, Lambert azimuthal equal-area, one dot per direction.
std::string sphere_figure(const std::vector<Vec3>& directions, const std::string& what, const std::string& id) {
  const int W = 760, H = 362, R = 140;
  std::string o = "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"plot\" data-figure=\"" + id + "\" viewBox=\"0 0 " +
                  std::to_string(W) + " " + std::to_string(H) + "\" width=\"100%\" role=\"img\">\n"
                  "<title>Magnetometer sampling directions</title>\n"
                  "<text x=\"20\" y=\"20\" class=\"plot-title\">" + xml_escape(what) + " (sensor frame), equal-area, two hemispheres</text>\n";
  for (int hemi = 0; hemi < 2; ++hemi) {
    const double cx = 200 + hemi * 360, cy = 175;
    o += "<circle class=\"frame\" cx=\"" + fmt::format("{:.1f}", cx) + "\" cy=\"" + fmt::format("{:.1f}", cy) + "\" r=\"" + std::to_string(R) + "\"/>\n";
    o += "<text class=\"axis-label\" x=\"" + fmt::format("{:.1f}", cx) + "\" y=\"" + fmt::format("{:.1f}", cy + R + 22) + "\" text-anchor=\"middle\">" +
         (hemi == 0 ? "+z hemisphere (x right, y up)" : "-z hemisphere (x right, y up)") + "</text>\n";
  }
  // The sampled directions.
  for (const Vec3& u : directions) {
    const int hemi = u.z() >= 0 ? 0 : 1;
    const double k = std::sqrt(2.0 / (1.0 + std::abs(u.z())));  // equal-area radius scale
    const double px = 200 + hemi * 360 + R / std::sqrt(2.0) * k * u.x(), py = 175 - R / std::sqrt(2.0) * k * u.y();
    o += "<circle class=\"mark\" cx=\"" + fmt::format("{:.1f}", px) + "\" cy=\"" + fmt::format("{:.1f}", py) + "\" r=\"1.3\" fill=\"#1f77b4\" fill-opacity=\"0.5\"/>";
  }
  o += "\n<text class=\"axis-label\" x=\"20\" y=\"" + std::to_string(H - 6) + "\">x, y: sensor-frame direction (unit vector)</text>\n</svg>\n";
  return o;
}

std::string poses_figure(const SensorResult& s, const std::string& id) {
  std::string o = "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"plot\" data-figure=\"" + id +
                  "\" viewBox=\"0 0 760 120\" width=\"100%\" role=\"img\">\n<title>Course poses held</title>\n"
                  "<text x=\"10\" y=\"18\" class=\"plot-title\">The course's ten poses: held (filled) or missing</text>\n";
  int i = 0;
  for (const Pose& p : course_poses()) {
    const bool done = std::find(s.poses_covered.begin(), s.poses_covered.end(), p.name) != s.poses_covered.end();
    const int x = 10 + 75 * i;
    o += "<rect class=\"pose\" data-held=\"" + std::string(done ? "1" : "0") + "\" x=\"" + std::to_string(x) +
         "\" y=\"32\" width=\"66\" height=\"40\" rx=\"5\" fill=\"" + (done ? "#2ca02c" : "#fff") + "\" stroke=\"#333\"/>";
    o += "<text x=\"" + std::to_string(x + 33) + "\" y=\"90\" text-anchor=\"middle\" class=\"tick\">" + xml_escape(p.name) + "</text>\n";
    ++i;
  }
  o += "<text class=\"axis-label\" x=\"10\" y=\"112\">pose (course order)</text>\n</svg>\n";
  return o;
}

// MotionCal's 100 cells in their six bands (north first), shaded by count, and ArduPilot's 80
// geodesic sections, hit or not.
std::string coverage_figure(const SphereCoverage& c, const std::string& id) {
  static const int first[6] = {0, 1, 16, 50, 84, 99}, count[6] = {1, 15, 34, 34, 15, 1};
  static const char* band[6] = {"N cap", "N 43-79", "N 0-43", "S 0-43", "S 43-79", "S cap"};
  std::string o = "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"plot\" data-figure=\"" + id +
                  "\" viewBox=\"0 0 760 250\" width=\"100%\" role=\"img\">\n<title>Magnetometer coverage</title>\n"
                  "<text x=\"10\" y=\"18\" class=\"plot-title\">Coverage: " + std::to_string(c.occupied) + " of 100 cells (gaps " +
                  fmt::format("{:.1f}", c.gaps_pct) + " %), " + std::to_string(c.geodesic_hit) + " of 80 sections</text>\n";
  for (int b = 0; b < 6; ++b) {
    const double y = 30 + 20.0 * b, w = 600.0 / count[b];
    o += "<text class=\"tick\" x=\"70\" y=\"" + fmt::format("{:.1f}", y + 13) + "\" text-anchor=\"end\">" + band[b] + "</text>";
    for (int k = 0; k < count[b]; ++k) {
      const int n = c.cells[static_cast<std::size_t>(first[b] + k)];
      o += "<rect class=\"cell\" data-count=\"" + std::to_string(n) + "\" x=\"" + fmt::format("{:.1f}", 80 + w * k) + "\" y=\"" + fmt::format("{:.1f}", y) +
           "\" width=\"" + fmt::format("{:.1f}", w - 1) + "\" height=\"18\" fill=\"" + (n >= 3 ? "#1f77b4" : n > 0 ? "#9ecae1" : "#fff") +
           "\" stroke=\"#999\"/>";
    }
    o += "\n";
  }
  o += "<text class=\"tick\" x=\"70\" y=\"173\" text-anchor=\"end\">sections</text>";
  for (int k = 0; k < 80; ++k)
    o += "<rect class=\"section\" data-hit=\"" + std::string(c.geodesic[static_cast<std::size_t>(k)] ? "1" : "0") + "\" x=\"" +
         fmt::format("{:.1f}", 80 + 7.5 * k) + "\" y=\"160\" width=\"6.5\" height=\"18\" fill=\"" +
         (c.geodesic[static_cast<std::size_t>(k)] ? "#2ca02c" : "#fff") + "\" stroke=\"#999\"/>";
  o += "\n<text class=\"axis-label\" x=\"10\" y=\"205\">cells: MotionCal's equal-area bands (dark: 3 or more samples, light: 1-2, "
       "white: none);</text>\n<text class=\"axis-label\" x=\"10\" y=\"222\">sections: ArduPilot's 80 geodesic sections "
       "(green: hit)</text>\n</svg>\n";
  return o;
}

std::string param_table(const SensorResult& s) {
  const Calibration& c = s.calibration;
  std::string t = "<p>" + xml_escape(display_params_legend(c)) + "</p>\n<table><tr><th class=\"l\">parameter</th><th>value</th>"
                  "<th>1&sigma;</th><th class=\"l\">unit</th></tr>\n";
  for (ParamView p : display_params(c)) {
    // The flight model's interference k: field per ampere or per unit throttle (0..1).
    if (p.name.rfind("k_", 0) == 0 && s.flight && !s.flight->interference_source.empty())
      p.unit = c.calibrated_unit + (s.flight->interference_source == "throttle" ? " per unit throttle" : "/A");
    t += "<tr><td class=\"l\">" + xml_escape(p.name) + "</td><td>" + fmt::format("{:.7g}", p.value) + "</td><td>" + fmt::format("{:.3g}", p.sigma) +
         "</td><td class=\"l\">" + xml_escape(p.unit.empty() ? "-" : p.unit) + "</td></tr>\n";
  }
  const std::string mu = matrix_unit(c);
  t += "</table>\n<p>calibrated = M&middot;(raw + b), M " + xml_escape(mu.empty() ? "dimensionless" : "in " + mu) + ", b in " +
       xml_escape(c.raw_unit) + ":</p><table>";
  for (int r = 0; r < 3; ++r) {
    t += "<tr>";
    for (int q = 0; q < 3; ++q) t += "<td>" + fmt::format("{:.7g}", c.affine.M(r, q)) + "</td>";
    t += "<td class=\"l\">b = " + fmt::format("{:.7g}", c.affine.b(r)) + "</td></tr>";
  }
  t += "</table>\n";
  return t;
}

// The parameters each firmware would be given (as --export writes them), or why not.
std::string exports_section(const InputResult& r) {
  if (r.calibrations.empty()) return {};
  const Registry reg = Registry::with_builtins();
  std::string o = "<h2>Firmware parameters</h2>\n";
  for (Firmware fw : {Firmware::kPx4, Firmware::kArduPilot}) {
    const std::string name(to_string(fw));
    auto ex = reg.exporter(name);
    if (!ex) continue;
    o += std::string("<h3>") + (fw == Firmware::kPx4 ? "PX4 (.params)" : "ArduPilot (.param)") + "</h3>\n";
    auto text = (*ex)->render(r, ExportOptions{});
    if (!text) {
      o += "<p class=\"fail\">not exported: " + xml_escape(text.error().message) + "</p>\n";
      continue;
    }
    auto params = parse_param_text(*text, name);
    if (!params) continue;
    o += "<table class=\"export\" data-firmware=\"" + std::string(name) + "\"><tr><th class=\"l\">parameter</th><th>value</th></tr>\n";
    for (const auto& [k, v] : *params)
      o += "<tr class=\"export-row\"><td class=\"l\">" + xml_escape(k) + "</td><td>" + fmt::format("{:.9g}", v) + "</td></tr>\n";
    o += "</table>\n";
  }
  return o;
}

// Why a sensor failed: the message, its raw stream with the holds found and refused, the holds
// in a table with why each ends where it does, and where its readings point.
std::string failure_section(const SensorFailure& fl, int* fig) {
  const std::string name = std::string(to_string(fl.sensor.kind)) + std::to_string(fl.sensor.instance);
  std::string o = "<h2>" + name + ": not calibrated</h2><p class=\"fail\">" + xml_escape(fl.error.message) + "</p>\n";
  if (fl.plot) {
    o += raw_stream_figure(*fl.plot, fl.sensor.kind, fl.sensor.kind == SensorKind::kAccel ? "m/s^2" : "gauss", {},
                           name + "-diagstream-" + std::to_string(++*fig));
    o += sphere_figure(fl.plot->directions,
                       fl.sensor.kind == SensorKind::kMag ? "Raw magnetometer directions about their centroid" : "Raw accelerometer directions",
                       name + "-diagsphere-" + std::to_string(++*fig));
  }
  if (fl.detection) {
    const std::int64_t t0 = fl.plot ? fl.plot->t0_us : 0;
    auto sec = [&](std::int64_t us) { return fmt::format("{:.3f}", static_cast<double>(us - t0) * 1e-6); };
    // An empty table showed only its header: "none" instead.
    o += "<h3>Holds found</h3>";
    if (fl.detection->intervals.empty()) o += "<p class=\"none\">none</p>\n";
    else o += "<table><tr><th>from (s)</th><th>to (s)</th><th>length (s)</th><th class=\"l\">start</th><th class=\"l\">end</th></tr>\n";
    for (const StaticInterval& h : fl.detection->intervals)
      o += "<tr class=\"hold\"><td>" + sec(h.t_begin_us) + "</td><td>" + sec(h.t_end_us) + "</td><td>" +
           fmt::format("{:.2f}", static_cast<double>(h.t_end_us - h.t_begin_us) * 1e-6) + "</td><td class=\"l\">" +
           xml_escape(std::string(to_string(h.begin_cut))) + "</td><td class=\"l\">" + xml_escape(std::string(to_string(h.end_cut))) +
           "</td></tr>\n";
    if (!fl.detection->intervals.empty()) o += "</table>\n";
    o += "<h3>Refused as holds</h3>";
    if (fl.detection->rejected.empty()) o += "<p class=\"none\">none</p>\n";
    else o += "<table><tr><th>from (s)</th><th>to (s)</th><th class=\"l\">reason</th><th class=\"l\">why</th></tr>\n";
    for (const RejectedHold& h : fl.detection->rejected)
      o += "<tr class=\"rejected\"><td>" + sec(h.t_begin_us) + "</td><td>" + sec(h.t_end_us) + "</td><td class=\"l\">" +
           xml_escape(std::string(to_string(h.reason))) + "</td><td class=\"l\">" + xml_escape(h.why) + "</td></tr>\n";
    if (!fl.detection->rejected.empty()) o += "</table>\n";
  }
  return o;
}

std::string uncertainty_text(const SensorResult& s) {
  const Quality& q = *s.quality;
  if (s.calibration.sensor.kind == SensorKind::kAccel)
    return "Uncertainty: worst-case tilt error " + fmt::format("{:.3g}", q.tilt_error_deg) + "&deg; (1&sigma;).";
  const std::string from = q.inclination_source == "wmm" ? "WMM" : q.inclination_source == "measured" ? "measured dip, no position"
                                                                                                       : "assumed, no position and no dip";
  // The worst-case heading error is the sphere judge's, from a sphere fit's σ; a flight fit's
  // heading figure is its heading against the log's yaw (below).
  if (s.method == "flight") return "Method flight: " + xml_escape(s.method_reason) + ".";
  return "Uncertainty: worst-case heading error " + fmt::format("{:.3g}", q.heading_error_deg) + "&deg; (1&sigma;) at inclination " +
         fmt::format("{:.1f}", q.inclination_deg) + "&deg; (" + from + ").";
}

std::string checks_table(const Quality& q) {
  std::string t = "<p><b>Verdict:</b> " + xml_escape(q.verdict) + "</p>\n<table><tr><th class=\"l\">check</th><th class=\"l\">who</th>"
                  "<th>value</th><th class=\"l\">threshold</th><th class=\"l\">result</th></tr>\n";
  for (const Check& c : q.checks) {
    t += "<tr><td class=\"l\">" + xml_escape(c.name) + "</td><td class=\"l\">" + xml_escape(c.who) + "</td><td>" + fmt::format("{:.4g}", c.value) +
         " " + xml_escape(c.unit) + "</td><td class=\"l\">" + xml_escape(c.threshold) + "</td><td class=\"l " +
         (c.pass ? "pass\">pass" : "fail\">fail") + "</td></tr>\n";
  }
  t += "</table>\n";
  if (!q.advice.empty()) {
    t += "<p><b>Advice</b></p><ul>";
    for (const auto& a : q.advice) t += "<li>" + xml_escape(a) + "</li>";
    t += "</ul>\n";
  }
  return t;
}

}  // namespace

// The gyroscope: for each rotation between holds, how far from the gravity direction measured
// in the next hold the integrated gyro puts the one measured in the first, before and after.
std::string gyro_figure(const GyroReport& g, const std::string& id) {
  SvgPlot plot("Gravity direction carried from hold to hold by the integrated gyro: angle to the one measured in the next hold",
               "transition", "error (deg)");
  std::vector<double> x, before, after;
  for (std::size_t i = 0; i < g.transitions.size(); ++i) {
    x.push_back(static_cast<double>(i + 1));
    before.push_back(g.transitions[i].error_before_deg);
    after.push_back(g.transitions[i].error_after_deg);
  }
  plot.points(x, before, "before (initial guess)", "#c0392b");
  plot.points(x, after, "after calibration", "#2471a3");
  plot.set_x_integer(true);
  std::string o = "<figure>" + plot.render(id) + "</figure>\n";
  auto v = [](const Vec3& d) { return fmt::format("({:+.4f}, {:+.4f}, {:+.4f})", d.x(), d.y(), d.z()); };
  o += "<table class=\"transitions\"><tr><th>#</th><th>turned (deg)</th><th>measured gravity direction</th>"
       "<th>predicted, after</th><th>error before (deg)</th><th>error after (deg)</th></tr>\n";
  for (std::size_t i = 0; i < g.transitions.size(); ++i) {
    const GyroTransition& t = g.transitions[i];
    o += fmt::format("<tr><td>{}</td><td>{:.1f}</td><td>{}</td><td>{}</td><td>{:.3f}</td><td>{:.3f}</td></tr>\n", i + 1, t.rotation_deg,
                     v(t.measured), v(t.predicted_after), t.error_before_deg, t.error_after_deg);
  }
  o += "</table>\n";
  if (!g.observability.undetermined.empty()) {
    std::string names;
    for (const auto& n : g.observability.undetermined) names += (names.empty() ? "" : ", ") + n;
    o += "<p>Not determined by these rotations (held at the guess): " + xml_escape(names) + ".</p>\n";
  }
  return o;
}

std::string html_report(const InputResult& r) {
  std::string o = "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>imucal report: " + xml_escape(r.input) +
                  "</title>\n" + kStyle + "</head><body>\n<h1>imucal report</h1>\n<p>Input <code>" + xml_escape(r.input) +
                  "</code> (" + xml_escape(r.format) + "), imucal " + xml_escape(r.imucal_version) + ".</p>\n";
  if (!r.combined_inputs.empty()) {  // --combine: every log in the fit; the figures are the first's
    o += "<p>Combined from " + std::to_string(r.combined_inputs.size()) + " logs of one vehicle:";
    for (const std::string& in : r.combined_inputs) o += " <code>" + xml_escape(in) + "</code>";
    o += ". The figures along the flight are the first log's.</p>\n";
  }
  if (r.field) {
    o += "<p>Field (" + xml_escape(r.field->model) + ", " + xml_escape(r.field->date) + "): F " + fmt::format("{:.0f}", r.field->F_nT) +
         " nT, inclination " + fmt::format("{:.2f}", r.field->I_deg) + "&deg;; normal gravity " + fmt::format("{:.5f}", r.field->g_mps2) + " m/s&sup2;.</p>\n";
  } else if (!r.calibrations.empty() || !r.failures.empty()) {
    o += "<p>No WMM: no position given; the magnetometer is normalised to its mean norm.</p>\n";
  }
  int fig = 0;
  for (const SensorResult& s : r.calibrations) {
    const std::string name = std::string(to_string(s.calibration.sensor.kind)) + std::to_string(s.calibration.sensor.instance);
    o += "<h2>" + name + ": " + xml_escape(s.calibration.model) + ", " + xml_escape(s.calibration.solver) + "</h2>\n";
    o += "<p>Residual RMS " + fmt::format("{:.4g}", s.before.rms) + " &rarr; " + fmt::format("{:.4g}", s.after.rms) + " " + xml_escape(s.target.unit) +
         " over " + std::to_string(s.after.n) + (s.points.empty() ? " samples" : " feature points") + "; " +
         std::to_string(s.summary.iterations) + " iterations, " + xml_escape(std::string(to_string(s.summary.termination))) + ".</p>\n";
    if (s.quality) o += "<p class=\"uncertainty\">" + uncertainty_text(s) + "</p>\n";
    if (s.plot) o += raw_stream_figure(*s.plot, s.calibration.sensor.kind, s.calibration.raw_unit, s.points, name + "-stream-" + std::to_string(++fig));
    if (s.plot || !s.points.empty()) o += residual_figure(s, name + "-residual-" + std::to_string(++fig));
    o += cost_figure(s, name + "-cost-" + std::to_string(++fig));
    if (s.gyro) {
      o += gyro_figure(*s.gyro, name + "-transitions-" + std::to_string(++fig));
    } else if (s.calibration.sensor.kind == SensorKind::kAccel) {
      o += poses_figure(s, name + "-poses-" + std::to_string(++fig));
      o += pitch_figure(s, name + "-pitch-" + std::to_string(++fig));
    } else {
      if (s.plot) o += sphere_figure(s.plot->directions, "Magnetometer directions", name + "-sphere-" + std::to_string(++fig));
      if (s.quality && s.quality->sphere) o += coverage_figure(*s.quality->sphere, name + "-coverage-" + std::to_string(++fig));
      o += detail::flight_figures_html(s, name, &fig);
    }
    o += "<h3>Parameters</h3>\n" + param_table(s);
    if (s.quality) o += "<h3>Checks</h3>\n" + checks_table(*s.quality);
  }
  if (r.dip) {
    o += "<h2>Dip</h2><p class=\"dip\">Angle between calibrated gravity and the calibrated field: " + fmt::format("{:.2f}", r.dip->mean_deg) +
         " &plusmn; " + fmt::format("{:.2f}", r.dip->spread_deg) + "&deg; over " + std::to_string(r.dip->poses) + " poses, an inclination of " +
         fmt::format("{:.2f}", r.dip->mean_deg - 90) + "&deg;" +
         (r.dip->expected_deg ? "; the WMM expects " + fmt::format("{:.2f}", *r.dip->expected_deg) + "&deg;" : std::string("")) + ".</p>\n";
  }
  o += detail::compasses_section(r);
  o += detail::thermal_section(r, &fig);
  o += exports_section(r);
  for (const SensorFailure& fl : r.failures) o += failure_section(fl, &fig);
  if (!r.warnings.empty()) {
    o += "<h2>Warnings</h2><ul>";
    for (std::size_t i = 0; i < r.warnings.size() && i < 50; ++i) o += "<li>" + xml_escape(r.warnings[i]) + "</li>";
    o += "</ul>\n";
  }
  o += "</body></html>\n";
  return o;
}

std::string html_summary(const std::vector<InputResult>& results, const std::vector<std::string>& links) {
  std::string o = "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>imucal summary</title>\n" +
                  std::string(kStyle) + "</head><body>\n<h1>imucal summary: " + std::to_string(results.size()) + " inputs</h1>\n";
  std::map<std::string, std::vector<std::vector<double>>> by_key;
  std::map<std::string, std::vector<std::string>> names;
  o += "<table><tr><th class=\"l\">input</th><th class=\"l\">sensor</th><th class=\"l\">model</th><th>RMS after</th><th class=\"l\">parameters</th></tr>\n";
  for (std::size_t i = 0; i < results.size(); ++i) {
    const InputResult& r = results[i];
    for (const SensorResult& s : r.calibrations) {
      const std::string key = std::string(to_string(s.calibration.sensor.kind)) + std::to_string(s.calibration.sensor.instance) + " " + s.calibration.model;
      std::string ps;
      for (std::size_t k = 0; k < s.calibration.params.size(); ++k) ps += s.calibration.param_names[k] + " " + fmt::format("{:.5g}", s.calibration.params[k]) + " ";
      o += "<tr class=\"input-row\"><td class=\"l\"><a href=\"" + xml_escape(i < links.size() ? links[i] : "") + "\">" + xml_escape(r.input) +
           "</a></td><td class=\"l\">" + key.substr(0, key.find(' ')) + "</td><td class=\"l\">" + xml_escape(s.calibration.model) + "</td><td>" +
           fmt::format("{:.4g}", s.after.rms) + "</td><td class=\"l\">" + xml_escape(ps) + "</td></tr>\n";
      by_key[key].push_back(s.calibration.params);
      names[key] = s.calibration.param_names;
    }
    for (const SensorFailure& fl : r.failures) {
      o += "<tr class=\"input-row\"><td class=\"l\">" + xml_escape(r.input) + "</td><td class=\"l\">" + std::string(to_string(fl.sensor.kind)) +
           std::to_string(fl.sensor.instance) + "</td><td class=\"l fail\" colspan=\"3\">" + xml_escape(fl.error.message) + "</td></tr>\n";
    }
  }
  o += "</table>\n<h2>Consistency across inputs</h2>\n";
  for (const auto& [key, rows] : by_key) {
    if (rows.size() < 2) continue;
    o += "<h3>" + xml_escape(key) + " (" + std::to_string(rows.size()) + " inputs)</h3><table><tr><th class=\"l\">parameter</th><th>mean</th><th>spread (sd)</th></tr>\n";
    for (std::size_t k = 0; k < names[key].size(); ++k) {
      double m = 0, v = 0;
      for (const auto& p : rows) m += p[k] / static_cast<double>(rows.size());
      for (const auto& p : rows) v += (p[k] - m) * (p[k] - m) / static_cast<double>(rows.size() - 1);
      o += "<tr><td class=\"l\">" + xml_escape(names[key][k]) + "</td><td>" + fmt::format("{:.6g}", m) + "</td><td>" + fmt::format("{:.3g}", std::sqrt(v)) + "</td></tr>\n";
    }
    o += "</table>\n";
  }
  o += "</body></html>\n";
  return o;
}

}  // namespace imucal
