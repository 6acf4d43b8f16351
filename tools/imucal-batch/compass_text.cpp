// The compass check and the heading change in imucal-batch's table.

#include "compass_text.hpp"

#include <fmt/format.h>

#include "imucal/pipeline.hpp"

namespace imucal::batch {

namespace {

std::string name(SensorId id) { return id.instance < 0 ? std::string("WMM") : sensor_name(id); }

std::string comparison_line(const CompassComparison& c) {
  return fmt::format("    {} vs {}: angle {:.1f} deg (95 % {:.1f}), XY angle {:.1f} deg (95 % {:.1f}), XY difference {:.0f} mG "
                     "(95 % {:.0f}); {}{}\n",
                     name(c.a), name(c.b), c.xyz_angle_deg.median, c.xyz_angle_deg.p95, c.xy_angle_deg.median, c.xy_angle_deg.p95,
                     1e3 * c.xy_length_diff_gauss.median, 1e3 * c.xy_length_diff_gauss.p95, c.consistent ? "consistent" : "INCONSISTENT",
                     c.fail_fraction > 0 ? fmt::format(" ({:.1f} % of {} samples over a limit)", 100 * c.fail_fraction, c.samples) : "");
}

}  // namespace

std::string heading_text(const SensorResult& s) {
  if (!s.heading) return {};
  const HeadingReport& h = *s.heading;
  return fmt::format("    heading against the log's yaw: mean {:+.2f} deg, RMS {:.2f} deg ({}) -> mean {:+.2f} deg, RMS {:.2f} deg "
                     "(new calibration), declination {:.2f} deg\n",
                     h.before.mean_deg, h.before.rms_deg, h.before_source == "log" ? "the log's calibration" : "raw, the log applied none",
                     h.after.mean_deg, h.after.rms_deg, h.declination_deg);
}

std::string compasses_text(const InputResult& r) {
  if (!r.compasses) return {};
  const CompassReport& c = *r.compasses;
  std::string t = fmt::format("  compasses (ArduPilot's check: angle <= {:.0f} deg, XY angle <= {:.0f} deg, XY difference <= {:.0f} mG; "
                              "reference {}):\n",
                              c.thresholds.max_xyz_angle_deg, c.thresholds.max_xy_angle_deg, 1e3 * c.thresholds.max_xy_length_diff_gauss,
                              c.reference == "wmm" ? "the WMM vector in the body frame by the log's attitude" : c.reference);
  for (const CompassComparison& p : c.pairs) t += comparison_line(p);
  for (const CompassComparison& p : c.vs_reference) t += comparison_line(p);
  for (const RotationCheck& rc : c.rotations) {
    if (rc.samples == 0) continue;
    const SensorRotation* best = ardupilot_rotation(rc.best_relative_id);
    if (rc.wrong)
      t += fmt::format("    {}: WRONG ROTATION: {:.0f} mG RMS as mounted, {:.0f} mG after {} ({:.1f} times better{}); suggest {}\n",
                       sensor_name(rc.id), 1e3 * rc.rms_current_gauss, 1e3 * rc.rms_best_gauss, best ? best->name : "?", rc.ratio,
                       rc.ambiguous ? ", but another rotation is nearly as good" : "", rc.suggestion);
    else if (rc.best_relative_id == 0)
      t += fmt::format("    {}: rotation as mounted fits best of the listed rotations ({:.0f} mG RMS, the next {:.0f} mG)\n", sensor_name(rc.id),
                       1e3 * rc.rms_current_gauss, 1e3 * rc.rms_second_gauss);
    else  // another fits a little better, by less than the check asks of a wrong mounting
      t += fmt::format("    {}: rotation as mounted is as good as any listed ({:.0f} mG RMS; {} gives {:.0f} mG, too little better to call the mounting wrong)\n",
                       sensor_name(rc.id), 1e3 * rc.rms_current_gauss, best ? best->name : "?", 1e3 * rc.rms_best_gauss);
  }
  for (const CompassRank& k : c.ranking) {
    if (!k.judged) {  // why says which: not calibrated here, or nothing to compare it with
      t += fmt::format("    {}: {}\n", sensor_name(k.id), k.why);
      continue;
    }
    t += fmt::format("    {}: {}{}, {:.0f} mG RMS {}: {}\n", sensor_name(k.id), k.trusted ? "trusted" : "NOT TRUSTED",
                     k.priority ? fmt::format(", priority {}", k.priority) : "", 1e3 * k.quality_gauss,
                     c.reference == "wmm" ? "against the WMM vector" : "fit residual", k.why);
  }
  if (!c.suggestions.empty()) {
    t += "    suggest:";
    for (std::size_t i = 0; i < c.suggestions.size(); ++i) t += (i ? "; " : " ") + c.suggestions[i];
    t += "\n";
  }
  for (const std::string& n : c.notes) t += "    note: " + n + "\n";
  return t;
}

}  // namespace imucal::batch
