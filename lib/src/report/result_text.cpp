#include <algorithm>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <iterator>

#include "imucal/calibrate.hpp"

namespace imucal {

namespace {

// A magnetometer's method and why; a flight fit's lag, interference and the terms it held.
void method_text(const SensorResult& s, std::back_insert_iterator<std::string> out) {
  if (s.calibration.sensor.kind != SensorKind::kMag) return;
  if (const SensorFrame& f = s.calibration.frame; !f.identity())
    fmt::format_to(out, "    frame: the firmware turns this compass into the body frame ({}); M, b and k below are in the compass's own axes\n",
                   f.source.empty() ? "a rotation" : f.source);
  if (s.method != "flight") return;
  fmt::format_to(out, "    method {}: {}\n", s.method, s.method_reason);
  if (!s.flight) return;
  const FlightReport& f = *s.flight;
  fmt::format_to(out, "    flight: attitude from {}; lag {:.3f} s; field vector residual RMS {:.4f} -> {:.4f} gauss; {} samples dropped for fast rotation\n",
                 f.attitude_source.empty() ? "?" : f.attitude_source, f.lag_s, f.rms_before_gauss, f.rms_after_gauss, f.dropped_fast);
  if (!f.interference_source.empty()) {
    // A term the flight did not determine is held, not measured as zero.
    std::string axes;
    const char* names[3] = {"k_x", "k_y", "k_z"};
    int held = 0;
    for (int i = 0; i < 3; ++i) {
      const bool h = std::find(f.undetermined.begin(), f.undetermined.end(), names[i]) != f.undetermined.end();
      held += h;
      axes += (i ? ", " : "") + (h ? std::string("held") : fmt::format("{:.3f}", 1e3 * f.per_unit(i)));
    }
    if (held == 3)
      fmt::format_to(out, "    interference ({}): not determined by the flight; not exported (the vehicle keeps its own)\n",
                     f.interference_source);
    else
      fmt::format_to(out, "    interference ({}): [{}] {}\n", f.interference_source, axes,
                     f.interference_source == "throttle" ? "mGauss at full throttle" : "mGauss/A");
  }
  if (!f.undetermined.empty())
    fmt::format_to(out, "    not determined by the flight (held at the log's calibration): {}\n", fmt::join(f.undetermined, ", "));
  // --combine: what each log brought, and what it would have determined alone.
  for (const FlightLogPart& p : f.inputs) {
    std::vector<std::string> held;
    for (const std::string& n : f.determined)
      if (std::find(p.determined_alone.begin(), p.determined_alone.end(), n) == p.determined_alone.end()) held.push_back(n);
    fmt::format_to(out, "    from {}: {}{}, attitude {}, {}, lag {:.3f} s, {} samples; alone it {}\n", p.input, "mag" + std::to_string(p.instance),
                   p.device_id ? fmt::format(" (id {})", p.device_id) : "", p.attitude_source, p.field_model, p.lag_s, p.samples_used,
                   held.empty() ? std::string("determines the same") : fmt::format("leaves {} undetermined", fmt::join(held, ", ")));
  }
}

bool same_units(const Calibration& c) { return c.raw_unit == c.calibrated_unit; }
bool counts(const Calibration& c) { return c.raw_unit_kind() == Unit::kCounts; }
// Parameter kinds by the built-in models' names: offsets b* (the flight model's b_x too), scales s* (M_ii = 1 + s),
// ellipsoid terms e** (M = I + E), cross-axis t** (rad).
bool is_offset(const std::string& n) { return (n.size() == 2 || (n.size() == 3 && n[1] == '_')) && n[0] == 'b'; }  // bx, flight b_x
bool is_scale(const std::string& n) { return n.size() == 2 && n[0] == 's'; }
bool is_soft(const std::string& n) { return n.size() == 3 && n[0] == 'e'; }
bool is_cross(const std::string& n) { return n.size() == 3 && n[0] == 't'; }
}  // namespace

std::string matrix_unit(const Calibration& c) {
  if (same_units(c)) return "";
  if (c.calibrated_unit == "normalized") return "1/" + c.raw_unit;
  return c.calibrated_unit + " per " + (counts(c) ? std::string("count") : c.raw_unit);
}

std::vector<ParamView> display_params(const Calibration& c) {
  std::vector<ParamView> out;
  const double n = c.normalized ? c.normalization : 1.0;
  for (std::size_t k = 0; k < c.params.size() && k < c.param_names.size(); ++k) {
    const std::string& name = c.param_names[k];
    const double v = c.params[k], s = k < c.sigma.size() ? c.sigma[k] : 0.0;
    if (is_offset(name)) {
      out.push_back({name, v * n, s * n, c.raw_unit});
    } else if (counts(c) && (is_scale(name) || (is_soft(name) && name[1] == name[2]))) {
      // From counts, 1 + s is the M entry itself (m/s^2 per count), not a small correction.
      out.push_back({(is_scale(name) ? "k" : "M") + name.substr(1), (1 + v) / n, s / n, matrix_unit(c)});
    } else if (counts(c) && is_soft(name)) {
      out.push_back({"M" + name.substr(1), v / n, s / n, matrix_unit(c)});
    } else if (is_cross(name)) {
      out.push_back({name, v, s, "rad"});
    } else {
      out.push_back({name, v, s, ""});
    }
  }
  return out;
}

std::string display_params_legend(const Calibration& c) {
  bool off = false, scale = false, soft = false, cross = false, other = false;
  for (const std::string& n : c.param_names) {
    off = off || is_offset(n), scale = scale || is_scale(n), soft = soft || is_soft(n), cross = cross || is_cross(n);
    other = other || !(is_offset(n) || is_scale(n) || is_soft(n) || is_cross(n));
  }
  std::string l;
  auto add = [&](const std::string& s) { l += (l.empty() ? "" : "; ") + s; };
  if (cross) add("t: axis non-orthogonality, rad");
  if (counts(c)) {
    if (scale) add("k = M_ii, " + matrix_unit(c) + (cross ? " (M = T*diag(k))" : ""));
    if (soft) add("M entries, " + matrix_unit(c));
  } else {
    // A normalized fit's E and s live in the fitted space: M = (I + E) / normalization.
    const std::string over = c.normalized ? " / " + fmt::format("{:.6g}", c.normalization) + " " + c.raw_unit : "";
    if (scale)
      add("s dimensionless, " + std::string(cross ? "M = T*diag(1 + s)" : "M = diag(1 + s)") + over);
    if (soft) add("E dimensionless, M = (I + E)" + over);
  }
  if (off) add("b in " + c.raw_unit);
  if (other) add("other names: the model's own, as fitted");
  return l;
}

std::string SensorResult::brief() const {
  std::string o;
  auto out = std::back_inserter(o);
  const Calibration& c = calibration;
  fmt::format_to(out, "  {}{}: model {}, solver {}, {} iterations, {}\n", to_string(c.sensor.kind), c.sensor.instance, c.model,
                 c.solver, summary.iterations, to_string(summary.termination));
  method_text(*this, out);
  fmt::format_to(out, "    target {:.6g} {} ({})", target.value, target.unit, target.source);
  if (c.normalized) fmt::format_to(out, ", mean norm {:.6g} {}", target.mean_norm, c.raw_unit);
  fmt::format_to(out, "\n    params ± 1σ ({})", display_params_legend(c));
  const std::vector<ParamView> pv = display_params(c);
  for (std::size_t k = 0; k < pv.size(); ++k) {
    if (k % 3 == 0) o += "\n     ";
    fmt::format_to(out, " {:>4} = {:>12.6g} ± {:<9.3g} {:<7}", pv[k].name, pv[k].value, pv[k].sigma, pv[k].unit);
  }
  const std::string mu = matrix_unit(c);
  fmt::format_to(out, "\n    M (calibrated = M·(raw + b); M {}, b in {})", mu.empty() ? std::string("dimensionless") : "in " + mu,
                 c.raw_unit);
  for (int r = 0; r < 3; ++r)
    fmt::format_to(out, "\n      [{:>13.7g} {:>13.7g} {:>13.7g}]   b = {:>13.7g}", c.affine.M(r, 0), c.affine.M(r, 1), c.affine.M(r, 2),
                   c.affine.b(r));
  const std::string& unit = target.unit;
  const char* over = points.empty() ? "samples" : "feature points";
  if (counts(c)) {
    // |raw| in counts against a target in m/s^2 would be a meaningless number.
    fmt::format_to(out, "\n    residual |c|-target: RMS {:.4g} {}, max {:.4g} {} over {} {} (raw counts: no residual before)",
                   after.rms, unit, after.max, unit, after.n, over);
  } else {
    fmt::format_to(out, "\n    residual |c|-target: RMS {:.4g} → {:.4g} {}, max {:.4g} → {:.4g} {} over {} {}", before.rms,
                   after.rms, unit, before.max, after.max, unit, after.n, over);
  }
  if (c.normalized && !counts(c)) {
    const double n = target.mean_norm;
    fmt::format_to(out, " (x {:.6g} {}: RMS {:.4g} → {:.4g} {})", n, c.raw_unit, before.rms * n, after.rms * n, c.raw_unit);
  }
  if (autopilot)
    fmt::format_to(out, "\n    with the autopilot's calibration: RMS {:.4g} {}, max {:.4g} {}", autopilot->rms, unit, autopilot->max,
                   unit);
  if (!points.empty()) {
    fmt::format_to(out, "\n    orientations: {} distinct; course poses seen {}/10", distinct_orientations, poses_covered.size());
    for (const auto& p : poses_covered) o += " " + p;
  }
  o += "\n";
  return o;
}

}  // namespace imucal
