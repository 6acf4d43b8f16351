// The compass check and the heading in the result JSON (docs/json-schema.md).

#include "report/compass_json.hpp"

#include "imucal/pipeline.hpp"

namespace imucal::detail {

namespace {

using json = nlohmann::ordered_json;

json spread(const SpreadStats& s) { return {{"median", s.median}, {"p95", s.p95}, {"max", s.max}}; }
std::string name(SensorId id) { return id.instance < 0 ? std::string("wmm") : sensor_name(id); }

json comparison(const CompassComparison& c) {
  return {{"a", name(c.a)},
          {"b", name(c.b)},
          {"samples", c.samples},
          {"xyz_angle_deg", spread(c.xyz_angle_deg)},
          {"xy_angle_deg", spread(c.xy_angle_deg)},
          {"xy_length_diff_gauss", spread(c.xy_length_diff_gauss)},
          {"vector_rms_gauss", c.vector_rms_gauss},
          {"fail_fraction", c.fail_fraction},
          {"consistent", c.consistent}};
}

json rotation(const RotationCheck& r) {
  const SensorRotation* best = ardupilot_rotation(r.best_relative_id);
  return {{"sensor", name(r.id)},
          {"reference", r.reference},
          {"samples", r.samples},
          {"current_orient", r.current_orient_id},
          {"rms_current_gauss", r.rms_current_gauss},
          {"best_relative", r.best_relative_id},
          {"best_relative_name", best ? best->name : ""},
          {"rms_best_gauss", r.rms_best_gauss},
          {"rms_second_gauss", r.rms_second_gauss},
          {"ratio", r.ratio},
          {"wrong", r.wrong},
          {"ambiguous", r.ambiguous},
          {"suggested_orient", r.suggested_orient_id ? json(*r.suggested_orient_id) : json(nullptr)},
          {"suggestion", r.suggestion}};
}

}  // namespace

nlohmann::ordered_json compasses_json(const CompassReport& r) {
  json pairs = json::array(), vs = json::array(), rots = json::array(), rank = json::array();
  for (const CompassComparison& c : r.pairs) pairs.push_back(comparison(c));
  for (const CompassComparison& c : r.vs_reference) vs.push_back(comparison(c));
  for (const RotationCheck& c : r.rotations) rots.push_back(rotation(c));
  for (const CompassRank& k : r.ranking)
    rank.push_back({{"sensor", name(k.id)}, {"device_id", k.device_id}, {"slot", k.slot}, {"trusted", k.trusted}, {"judged", k.judged},
                    {"priority", k.priority}, {"quality_gauss", k.quality_gauss}, {"why", k.why}});
  const CompassThresholds& t = r.thresholds;
  return {{"reference", r.reference},
          {"thresholds", {{"max_xyz_angle_deg", t.max_xyz_angle_deg}, {"max_xy_angle_deg", t.max_xy_angle_deg},
                          {"max_xy_length_diff_gauss", t.max_xy_length_diff_gauss}, {"max_fail_fraction", t.max_fail_fraction},
                          {"rotation_ratio", t.rotation_ratio}}},
          {"pairs", pairs},
          {"vs_reference", vs},
          {"rotations", rots},
          {"ranking", rank},
          {"suggestions", r.suggestions},
          {"notes", r.notes}};
}

nlohmann::ordered_json heading_json(const HeadingReport& h) {
  auto st = [](const HeadingStats& s) { return json{{"mean_deg", s.mean_deg}, {"rms_deg", s.rms_deg}, {"n", s.n}}; };
  return {{"before", st(h.before)}, {"after", st(h.after)}, {"declination_deg", h.declination_deg}, {"before_source", h.before_source}};
}

}  // namespace imucal::detail
