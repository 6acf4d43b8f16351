// imucal-batch's text: the table of one input, its warnings, failures and, with -v, holds.

#include "batch_text.hpp"
#include "compass_text.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace imucal::batch {

namespace {

// -v: every hold the detector found or refused, and why each end is where it is.
std::string holds_text(const StaticDetection& d) {
  auto sec = [](std::int64_t us) { return static_cast<double>(us) * 1e-6; };
  std::string t;
  for (const StaticInterval& h : d.intervals)
    t += fmt::format("    hold {:9.3f} - {:9.3f} s ({:.2f} s of a still run {:.3f} - {:.3f} s): start {}, end {}\n",
                     sec(h.t_begin_us), sec(h.t_end_us), sec(h.t_end_us - h.t_begin_us), sec(h.run_begin_us),
                     sec(h.run_end_us), to_string(h.begin_cut), to_string(h.end_cut));
  for (const RejectedHold& h : d.rejected)
    t += fmt::format("    not a hold {:9.3f} - {:9.3f} s: {}\n", sec(h.t_begin_us), sec(h.t_end_us), h.why);
  return t;
}

// "accel1 (sensor_accel): FAILED: 6 samples ..." with the sensor named once, however the
// message begins.
std::string failure_line(const SensorFailure& f) {
  const std::string sn = sensor_name(f.sensor);
  std::string label = sn, msg = f.error.message;
  if (msg.rfind(sn, 0) == 0) {
    std::string rest = msg.substr(sn.size());
    if (rest.rfind(" (", 0) == 0 && rest.find(')') != std::string::npos) {
      label += rest.substr(0, rest.find(')') + 1);
      rest = rest.substr(rest.find(')') + 1);
    }
    if (rest.rfind(": ", 0) == 0) rest = rest.substr(2);
    else if (!rest.empty() && rest.front() == ' ') rest = rest.substr(1);
    msg = rest;
  }
  return fmt::format("  {}: FAILED: {}\n", label, msg);
}

// The gyroscope's rotations: how well the calibration carries gravity from hold to hold, and
// what the rotations determine.
std::string gyro_text(const GyroReport& g) {
  double before = 0, after = 0;
  for (const GyroTransition& x : g.transitions) {
    before += x.error_before_deg * x.error_before_deg;
    after += x.error_after_deg * x.error_after_deg;
  }
  const double n = std::max<double>(1, static_cast<double>(g.transitions.size()));
  const Vec3& r = g.observability.rotation_deg_per_axis;
  std::string t = fmt::format("    rotations: {} between holds; gravity direction carried from hold to hold with RMS error {:.3g} -> {:.3g} deg "
                              "(before -> after); turned {:.0f}, {:.0f}, {:.0f} deg about x, y, z\n",
                              g.transitions.size(), std::sqrt(before / n), std::sqrt(after / n), r.x(), r.y(), r.z());
  if (!g.observability.undetermined.empty()) {
    std::string names;
    for (const auto& u : g.observability.undetermined) names += (names.empty() ? "" : ", ") + u;
    t += "    not determined by these rotations (held at the guess): " + names + "\n";
  }
  return t;
}

// Where the field's date came from, in words.
std::string date_source_text(const ExpectedField& f) {
  const std::string& source = f.date_source;
  if (source == "gps:GPS") return "from the log's GPS time";
  if (source.rfind("gps:", 0) == 0) return "from the GPS time in " + source.substr(4);
  if (source == "today") return "today's date: no --date, and " + (f.date_reason.empty() ? std::string("no GPS time in the input") : f.date_reason);
  return "from --date";
}

}  // namespace

// Warnings after a table: the first five, all with -v; summaries ("... dropped in all") before
// the per-reading lines ("...; reading dropped"), which once hid them.
// The thermal fits: range, how far each axis's offset moves, where it is zero, the scatter.
std::string thermal_text(const InputResult& r) {
  if (r.thermal_reason.empty() && r.thermal_refused.empty()) return {};
  std::string t = r.thermal_reason.empty() ? std::string() : "  thermal: " + r.thermal_reason + "\n";
  for (const ThermalResult& f : r.thermal) {
    const int n = f.poly.axes();
    std::string change, rms;
    for (int a = 0; a < n; ++a) {
      change += fmt::format("{}{:.3g}", a ? ", " : "", f.change(a));
      rms += fmt::format("{}{:.2g}", a ? ", " : "", f.residual_rms[static_cast<std::size_t>(a)]);
    }
    t += fmt::format("    {}{}{}: order {} over {:.1f}..{:.1f} degC (TREF {:.2f}): offset moves by {} {} over the range; ", to_string(f.sensor),
                     f.instance, f.device_id ? fmt::format(" (id {})", f.device_id) : "", f.poly.order(), f.poly.tmin_degc,
                     f.poly.tmax_degc, f.poly.tref_degc, change, f.unit);
    t += f.sensor == ThermalSensor::kGyro ? std::string("X0 is the whole bias at TREF")
                                          : fmt::format("zero at {:.2f} degC ({})", f.zero_at_degc, f.zero_at_source);
    t += fmt::format("; block scatter {} {} ({} blocks of {} samples, {} orientation{})\n", rms, f.unit, f.blocks.size(), f.samples,
                     f.orientations, f.orientations == 1 ? "" : "s");
  }
  for (const ThermalRefusal& f : r.thermal_refused) t += "  THERMAL FAILED " + f.sensor + ": " + f.reason + "\n";
  return t;
}

std::string warnings_text(const std::string& path, const std::vector<std::string>& warnings, bool verbose) {
  if (warnings.empty()) return {};
  std::vector<std::string> w = warnings;
  const auto per_reading = [](const std::string& x) { return x.size() >= 7 && x.compare(x.size() - 7, 7, "dropped") == 0; };
  std::stable_partition(w.begin(), w.end(), [&](const std::string& x) { return !per_reading(x); });
  std::string t = fmt::format("  {} warning{}:\n", w.size(), w.size() == 1 ? "" : "s");
  const std::size_t show = verbose ? w.size() : std::min<std::size_t>(w.size(), 5);
  for (std::size_t i = 0; i < show; ++i) t += "    " + path + ": " + w[i] + "\n";
  if (show < w.size()) t += fmt::format("    ... {} more (-v shows all; all are in the JSON)\n", w.size() - show);
  return t;
}

// The table of one input: field, each calibration with its judgement, dip, files, failures,
// warnings; -v adds solver details, feature points and holds.
std::string result_text(const InputResult& r, const JobResult& jr, const JobOptions& options) {
  const bool wants_mag = options.sensors.empty() || std::find(options.sensors.begin(), options.sensors.end(), SensorKind::kMag) != options.sensors.end();
  const auto& timings = r.timings_ms;
  std::string t = fmt::format("{} [{}]\n", r.input, r.format);
  if (r.field) {
    t += fmt::format("  field ({} at {:.5f}, {:.5f}, {:.0f} m, {} {}): F {:.0f} nT, I {:.2f} deg, D {:.2f} deg; g {:.5f} m/s^2\n",
                     r.field->model, r.position->lat_deg, r.position->lon_deg, r.position->alt_m, r.field->date,
                     date_source_text(*r.field), r.field->F_nT, r.field->I_deg, r.field->D_deg, r.field->g_mps2);
  } else if (!r.calibrations.empty() || !r.failures.empty()) {  // a warm-up alone needs no field
    t += std::string("  field: no WMM (no position given: --lat/--lon)") +
         (wants_mag ? "; magnetometer normalised to its mean norm\n" : "\n");
  }
  for (const SensorResult& s : r.calibrations) {
    t += s.brief();
    if (s.gyro) t += gyro_text(*s.gyro);
    if (s.device && s.device->slot >= 3 && s.device->firmware == Firmware::kArduPilot && s.calibration.sensor.kind == SensorKind::kMag)
      t += fmt::format("    ardupilot: no calibration slot: ArduPilot calibrates three compasses; {} = {} only lists this one as a "
                       "further detected device, so --export ardupilot leaves it out\n",
                       device_id_param(Firmware::kArduPilot, SensorKind::kMag, s.device->slot), s.device->device_id);
    else if (s.device && s.device->slot >= 0)
      t += fmt::format("    {} slot {} ({} = {}; {})\n", to_string(s.device->firmware), s.device->slot,
                       device_id_param(s.device->firmware, s.calibration.sensor.kind, s.device->slot), s.device->device_id,
                       s.device->source);
    if (!s.quality) continue;
    const Quality& q = *s.quality;
    if (s.calibration.sensor.kind == SensorKind::kAccel) {
      t += fmt::format("    uncertainty: worst-case tilt error {:.3g} deg (1 sigma)\n", q.tilt_error_deg);
    } else {
      if (q.sphere)
        t += fmt::format("    coverage: gaps {:.1f} %, variance {:.2f} %, wobble {:.2f} %, {} of 100 cells, {} of 80 sections\n",
                         q.sphere->gaps_pct, q.sphere->variance_pct, q.sphere->wobble_pct, q.sphere->occupied,
                         q.sphere->geodesic_hit);
      const char* from = q.inclination_source == "wmm"        ? "WMM"
                         : q.inclination_source == "measured" ? "measured dip, no position"
                                                              : "assumed: no position and no dip measured; the error is larger where the field dips";
      // The worst-case heading error is the sphere judge's figure from the sphere fit's σ; a
      // flight fit's own figure is its heading against the log's yaw.
      if (s.method != "flight")
        t += fmt::format("    uncertainty: worst-case heading error {:.3g} deg (1 sigma) at inclination {:.1f} deg ({})\n",
                         q.heading_error_deg, q.inclination_deg, from);
      t += heading_text(s);
    }
    t += "    verdict: " + q.verdict + "\n";
    for (const auto& a : q.advice) t += "    advice: " + a + "\n";
  }
  t += compasses_text(r);
  if (r.dip) {
    t += fmt::format("  dip: gravity-to-field angle {:.2f} +- {:.2f} deg over {} poses", r.dip->mean_deg, r.dip->spread_deg,
                     r.dip->poses);
    t += r.dip->expected_deg ? fmt::format(" (WMM expects {:.2f})\n", *r.dip->expected_deg) : std::string("\n");
  }
  if (r.decal_params) {
    const DecalReport& d = *r.decal_params;
    t += fmt::format("  firmware calibration undone with {}{} ({} formulas):", d.file, d.vehicle >= 0 ? fmt::format(", vehicle {}", d.vehicle) : "", d.firmware);
    for (const auto& [name, v] : d.values) t += fmt::format(" {} = {:.9g} (line {});", name, v, d.lines.count(name) ? d.lines.at(name) : 0);
    t.back() = '\n';
  }
  t += thermal_text(r);
  for (const auto& e : jr.exported) t += "  wrote " + e + "\n";
  for (const auto& e : jr.export_errors) t += "  EXPORT FAILED: " + e + "\n";
  for (const SensorFailure& f : r.failures) t += failure_line(f);
  t += warnings_text(r.input, r.warnings, options.verbose);
  if (!options.verbose) return t;
  t += "  time:";
  for (const auto& [what, ms] : timings) t += fmt::format(" {} {:.1f} ms;", what, ms);
  t += "\n";
  for (const SensorResult& s : r.calibrations) {
    t += fmt::format("  {} solver: {}\n", sensor_name(s.calibration.sensor), s.summary.brief());
    for (const PointReport& p : s.points) {
      t += fmt::format("    point {:>11} n={:<5} pitch {:7.2f} roll {:8.2f}  |a|-g {:+.5f} -> {:+.5f} {}\n", p.point.label,
                       p.point.count, p.pitch_deg, p.roll_deg, p.residual_before, p.residual_after, s.target.unit);
    }
    if (s.detection) t += holds_text(*s.detection);
  }
  for (const SensorFailure& f : r.failures) {
    if (!f.detection) continue;
    t += fmt::format("  {} (failed): {} holds, {} refused\n", sensor_name(f.sensor), f.detection->intervals.size(),
                     f.detection->rejected.size());
    t += holds_text(*f.detection);
  }
  return t;
}
}  // namespace imucal::batch
