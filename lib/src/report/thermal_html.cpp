#include "report/thermal_html.hpp"

#include <fmt/format.h>

#include "report/svg_plot.hpp"

namespace imucal::detail {

namespace {

const char* kAxisColour[3] = {"#c0392b", "#27ae60", "#2471a3"};
const char* kAxisName[3] = {"x", "y", "z"};

// Each block's offset as the fit sees it: its mean less its orientation's own level.
std::vector<std::vector<double>> measured_offsets(const ThermalResult& t, int axis) {
  std::vector<double> level(static_cast<std::size_t>(t.orientations), 0), count(level.size(), 0);
  for (const ThermalBlock& b : t.blocks) {
    level[static_cast<std::size_t>(b.group)] += b.mean(axis) - t.poly.offset(axis, b.temp_degc);
    count[static_cast<std::size_t>(b.group)] += 1;
  }
  std::vector<double> temp, off;
  for (const ThermalBlock& b : t.blocks) {
    const auto g = static_cast<std::size_t>(b.group);
    temp.push_back(b.temp_degc);
    off.push_back(b.mean(axis) - level[g] / count[g]);
  }
  return {temp, off};
}

std::string figure(const ThermalResult& t, const std::string& id) {
  const std::string name = std::string(to_string(t.sensor)) + std::to_string(t.instance);
  SvgPlot plot(name + ": offset against the chip's temperature (points: still blocks; lines: the fit the firmware applies)",
               "temperature (degC)", "offset (" + t.unit + ")");
  for (int a = 0; a < t.poly.axes(); ++a) {
    auto m = measured_offsets(t, a);
    const std::string axis = t.poly.axes() == 1 ? "" : std::string(" ") + kAxisName[a];
    plot.points(m[0], m[1], "measured" + axis, kAxisColour[a]);
    std::vector<double> tx, fy;
    for (int k = 0; k <= 60; ++k) {
      tx.push_back(t.poly.tmin_degc + (t.poly.tmax_degc - t.poly.tmin_degc) * k / 60.0);
      fy.push_back(t.poly.offset(a, tx.back()));
    }
    plot.line(tx, fy, "fit" + axis, kAxisColour[a]);
  }
  return "<figure>" + plot.render(id) + "</figure>\n";
}

std::string table(const ThermalResult& t) {
  std::string o = "<table class=\"thermal\"><tr><th>axis</th>";
  for (int k = 0; k <= t.poly.order(); ++k)
    o += k == 0 ? fmt::format("<th>X0 ({})</th>", t.unit)
                : fmt::format("<th>X{} ({}/degC{})</th>", k, t.unit, k == 1 ? std::string() : fmt::format("<sup>{}</sup>", k));
  o += "<th>block scatter</th></tr>\n";
  for (int a = 0; a < t.poly.axes(); ++a) {
    o += fmt::format("<tr><td>{}</td>", t.poly.axes() == 1 ? "-" : kAxisName[a]);
    for (int k = 0; k <= t.poly.order(); ++k) o += fmt::format("<td>{:.4g} &plusmn; {:.2g}</td>", t.poly.coeff(a, k), t.sigma(a, k));
    o += fmt::format("<td>{:.3g}</td></tr>\n", t.residual_rms[static_cast<std::size_t>(a)]);
  }
  return o + "</table>\n";
}

}  // namespace

std::string thermal_section(const InputResult& r, int* fig) {
  if (r.thermal_reason.empty() && r.thermal_refused.empty()) return {};
  std::string o = "<h2>Thermal compensation</h2>\n";
  if (!r.thermal_reason.empty()) o += "<p>Fitted because the input is " + xml_escape(r.thermal_reason) + ".</p>\n";
  for (const ThermalResult& t : r.thermal) {
    const std::string name = std::string(to_string(t.sensor)) + std::to_string(t.instance);
    o += fmt::format("<h3>{}</h3>\n<p>Order {} about TREF {:.2f} &deg;C, valid {:.1f} to {:.1f} &deg;C; {} still blocks ({} samples, "
                     "{:.0f} % of {:.0f} s still). ",
                     name, t.poly.order(), t.poly.tref_degc, t.poly.tmin_degc, t.poly.tmax_degc, t.blocks.size(), t.samples,
                     100 * t.still_fraction, t.duration_s);
    o += t.sensor == ThermalSensor::kGyro ? std::string("X0 is the whole bias at TREF.")
                                          : fmt::format("The offset is zero at {:.2f} &deg;C ({}).", t.zero_at_degc, xml_escape(t.zero_at_source));
    o += "</p>\n" + figure(t, name + "-thermal-" + std::to_string(++*fig)) + table(t);
    for (const std::string& n : t.notes) o += "<p>" + xml_escape(n) + "</p>\n";
  }
  for (const ThermalRefusal& f : r.thermal_refused) o += "<p class=\"failed\">" + xml_escape(f.sensor) + ": " + xml_escape(f.reason) + "</p>\n";
  return o;
}

}  // namespace imucal::detail
