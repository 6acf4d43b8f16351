#include <nlohmann/json.hpp>

#include "report/compass_json.hpp"
#include "report/thermal_json.hpp"

#include "imucal/version.hpp"
#include "imucal/result_json.hpp"
#include "imucal/input_result.hpp"
#include "imucal/calibrate.hpp"

namespace imucal {

namespace {

using json = nlohmann::ordered_json;

json vec(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }
json mat(const Mat3& m) {
  json out = json::array();
  for (int r = 0; r < 3; ++r) out.push_back(json::array({m(r, 0), m(r, 1), m(r, 2)}));
  return out;
}
json residuals(const Residuals& r) { return json{{"rms", r.rms}, {"max", r.max}}; }

json detection_json(const StaticDetection& d) {
  json j = {{"intervals", d.intervals.size()},
            {"window_samples", d.window_samples},
            {"noise_floor", d.noise_floor},
            {"threshold", d.threshold},
            {"rejected_short", d.rejected_short},
            {"rejected_rotating", d.rejected_drift},
            {"rejected_gyro", d.rejected_gyro}};
  json holds = json::array(), rejected = json::array();
  for (const StaticInterval& h : d.intervals)
    holds.push_back({{"t_begin_us", h.t_begin_us}, {"t_end_us", h.t_end_us}, {"run_begin_us", h.run_begin_us},
                     {"run_end_us", h.run_end_us}, {"begin_cut", std::string(to_string(h.begin_cut))},
                     {"end_cut", std::string(to_string(h.end_cut))}});
  for (const RejectedHold& h : d.rejected)
    rejected.push_back({{"t_begin_us", h.t_begin_us}, {"t_end_us", h.t_end_us},
                        {"reason", std::string(to_string(h.reason))}, {"why", h.why}});
  j["holds"] = holds;
  j["not_holds"] = rejected;
  return j;
}

// The gyroscope's rotations between holds and what they determine.
json gyro_json(const GyroReport& g) {
  json tr = json::array();
  for (const GyroTransition& t : g.transitions) {
    tr.push_back({{"t_from_us", t.t_from_us},
                  {"t_to_us", t.t_to_us},
                  {"rotation_deg", t.rotation_deg},
                  {"axis", vec(t.axis)},
                  {"measured", vec(t.measured)},
                  {"predicted_before", vec(t.predicted_before)},
                  {"predicted_after", vec(t.predicted_after)},
                  {"error_before_deg", t.error_before_deg},
                  {"error_after_deg", t.error_after_deg}});
  }
  const GyroObservability& o = g.observability;
  return {{"transitions", tr},
          {"observability",
           {{"rotation_deg_per_axis", vec(o.rotation_deg_per_axis)},
            {"determined", o.determined},
            {"undetermined", o.undetermined},
            {"condition", o.condition}}},
          {"bias_spread", g.bias_spread}};
}

// How the sensor was calibrated; a flight fit adds its interference, lag and which terms it
// determined (a sphere fit determines all of its own, or is refused).
void method_json(const SensorResult& s, json* j) {
  (*j)["method"] = s.method;
  (*j)["method_reason"] = s.method_reason;
  if (!s.flight) {
    (*j)["determined"] = s.calibration.param_names;
    return;
  }
  const FlightReport& f = *s.flight;
  const char* unit = f.interference_source == "throttle" ? "gauss/throttle" : "gauss/A";
  (*j)["interference"] = f.interference_source.empty() ? json(nullptr) : json{{"source", f.interference_source}, {"per_unit", vec(f.per_unit)}, {"unit", unit}};
  (*j)["attitude_source"] = f.attitude_source;
  (*j)["lag_s"] = f.lag_s;
  (*j)["determined"] = f.determined;
  (*j)["undetermined"] = f.undetermined;
  (*j)["flight"] = {{"rms_before_gauss", f.rms_before_gauss}, {"rms_after_gauss", f.rms_after_gauss}, {"dropped_fast", f.dropped_fast}};
  if (f.inputs.empty()) return;
  // --combine: every log pooled into this fit, and what it determined alone.
  json parts = json::array();
  for (const FlightLogPart& p : f.inputs) {
    json sigma = json::object();
    for (std::size_t k = 0; k < p.sigma_alone.size() && k < s.calibration.param_names.size(); ++k) sigma[s.calibration.param_names[k]] = p.sigma_alone[k];
    parts.push_back({{"input", p.input}, {"instance", p.instance}, {"device_id", p.device_id}, {"attitude_source", p.attitude_source},
                     {"field_model", p.field_model}, {"field_ned_gauss", vec(p.field_ned_gauss)}, {"lag_s", p.lag_s},
                     {"samples_used", p.samples_used}, {"determined_alone", p.determined_alone}, {"sigma_alone", sigma}});
  }
  (*j)["combined"] = parts;
}

// The heading against the log's yaw (a magnetometer in a log with attitude and a position).
void heading_into(const SensorResult& s, json* j) {
  if (s.heading) (*j)["heading"] = detail::heading_json(*s.heading);
}

json sensor_json(const SensorResult& s) {
  const Calibration& c = s.calibration;
  json j;
  j["sensor"] = std::string(to_string(c.sensor.kind));
  j["instance"] = c.sensor.instance;
  j["model"] = c.model;
  j["solver"] = c.solver;
  j["M"] = mat(c.affine.M);
  j["b"] = vec(c.affine.b);
  if (!c.frame.identity()) j["frame"] = {{"body_from_raw", mat(c.frame.body_from_raw)}, {"source", c.frame.source}};
  j["raw_unit"] = c.raw_unit;
  j["calibrated_unit"] = c.calibrated_unit;
  json params = json::object(), sigma = json::object();
  for (std::size_t k = 0; k < c.params.size(); ++k) {
    params[c.param_names[k]] = c.params[k];
    sigma[c.param_names[k]] = k < c.sigma.size() ? c.sigma[k] : 0.0;
  }
  j["params"] = params;
  j["sigma"] = sigma;
  json cov = json::array();
  for (Eigen::Index r = 0; r < c.covariance.rows(); ++r) {
    json row = json::array();
    for (Eigen::Index q = 0; q < c.covariance.cols(); ++q) row.push_back(c.covariance(r, q));
    cov.push_back(row);
  }
  j["covariance"] = cov;
  j["target"] = {{"value", s.target.value}, {"unit", s.target.unit}, {"source", s.target.source}};
  if (c.normalized) j["target"]["mean_norm"] = s.target.mean_norm;
  j["normalized"] = c.normalized;
  j["normalization"] = c.normalization;
  json res = {{"before", residuals(s.before)}, {"after", residuals(s.after)}, {"n", s.after.n}};
  if (s.autopilot) res["autopilot"] = residuals(*s.autopilot);
  j["residual"] = res;
  j["iterations"] = s.summary.iterations;
  j["termination"] = std::string(to_string(s.summary.termination));
  j["message"] = s.summary.message;
  j["cost_history"] = s.summary.cost_history;
  j["final_cost"] = s.summary.final_cost;
  j["residual_sigma"] = s.summary.residual_sigma;
  j["condition"] = s.summary.condition;
  j["distinct_orientations"] = s.distinct_orientations;
  j["poses_covered"] = s.poses_covered;
  j["samples_used"] = s.samples_used;
  method_json(s, &j);
  heading_into(s, &j);
  json rej = json::array();
  for (const RejectedReadings& r : s.rejected) {
    json e = {{"sensor", std::string(to_string(r.sensor.kind))}, {"instance", r.sensor.instance}, {"count", r.count},
              {"of", r.of}, {"limit", r.limit}, {"unit", r.unit}, {"first_index", r.first_index}};
    if (r.timed) e["first_t_us"] = r.first_t_us;
    e["first_value"] = vec(r.first_value);
    rej.push_back(e);
  }
  j["rejected_readings"] = rej;
  json pts = json::array();
  for (const PointReport& p : s.points) {
    pts.push_back({{"label", p.point.label},
                   {"raw", vec(p.point.mean)},
                   {"calibrated", vec(p.calibrated)},
                   {"count", p.point.count},
                   {"t_begin_us", p.point.t_begin_us},
                   {"t_end_us", p.point.t_end_us},
                   {"pitch_deg", p.pitch_deg},
                   {"roll_deg", p.roll_deg},
                   {"residual_before", p.residual_before},
                   {"residual_after", p.residual_after},
                   {"weight", p.weight}});
  }
  j["points"] = pts;
  json dw = json::array();
  for (const DownWeighted& d : s.summary.down_weighted)
    dw.push_back({{"index", d.index}, {"t_us", d.t_us}, {"residual", d.residual}, {"weight", d.weight}});
  j["down_weighted"] = dw;
  if (s.detection) j["still_detection"] = detection_json(*s.detection);
  if (s.device) {
    j["device"] = {{"firmware", std::string(to_string(s.device->firmware))}, {"device_id", s.device->device_id},
                   {"slot", s.device->slot}, {"source", s.device->source}};
    if (s.device->slot >= 0)
      j["device"]["id_parameter"] = device_id_param(s.device->firmware, c.sensor.kind, s.device->slot);
  }
  j["warnings"] = s.warnings;
  if (s.gyro) j["gyro"] = gyro_json(*s.gyro);
  if (s.quality) {
    const Quality& q = *s.quality;
    json checks = json::array();
    for (const Check& ck : q.checks) {
      checks.push_back({{"name", ck.name}, {"who", ck.who}, {"value", ck.value}, {"unit", ck.unit},
                        {"threshold", ck.threshold}, {"pass", ck.pass}, {"message", ck.message}});
    }
    json qj = {{"verdict", q.verdict}, {"checks", checks}, {"advice", q.advice}};
    if (s.calibration.sensor.kind == SensorKind::kAccel) {
      qj["tilt_error_deg"] = q.tilt_error_deg;
      qj["faces_covered"] = q.faces_covered;
    } else {
      // The sphere judge's worst case from the σ; a flight fit's σ do not bound its heading (that
      // is its `heading` against the log's yaw), so null there.
      qj["heading_error_deg"] = s.method == "flight" ? json(nullptr) : json(q.heading_error_deg);
      qj["inclination_deg"] = q.inclination_deg;
      qj["inclination_source"] = q.inclination_source;
    }
    if (q.sphere) {
      const SphereCoverage& sc = *q.sphere;
      qj["coverage"] = {{"gaps_pct", sc.gaps_pct},       {"variance_pct", sc.variance_pct},
                        {"wobble_pct", sc.wobble_pct},   {"fit_error_pct", sc.fit_error_pct},
                        {"cells_occupied", sc.occupied}, {"cells", sc.cells},
                        {"geodesic_sections_hit", sc.geodesic_hit}, {"geodesic", sc.geodesic}};
    }
    j["quality"] = qj;
  }
  return j;
}

json field_json(const ExpectedField& f) {
  return json{{"F_nT", f.F_nT}, {"H_nT", f.H_nT}, {"X_nT", f.X_nT}, {"Y_nT", f.Y_nT}, {"Z_nT", f.Z_nT},
              {"I_deg", f.I_deg}, {"D_deg", f.D_deg}, {"g_mps2", f.g_mps2}, {"model", f.model}, {"date", f.date},
              {"year", f.year}, {"date_source", f.date_source}, {"warnings", f.warnings}};
}

}  // namespace

namespace {

Expected<SensorResult> calibration_from_json(const json& c, std::size_t k) {
  const std::string where = "calibrations[" + std::to_string(k) + "]";
  SensorResult s;
  Calibration& cal = s.calibration;
  const auto kind = sensor_kind_from_string(c.at("sensor").get<std::string>());
  if (!kind) return make_error(ErrorCode::kInvalidArgument, where + ".sensor: '" + c.at("sensor").get<std::string>() + "' is not accel, gyro or mag");
  cal.sensor = SensorId{*kind, c.at("instance").get<int>()};
  cal.model = c.at("model").get<std::string>();
  cal.solver = c.value("solver", std::string());
  for (int r = 0; r < 3; ++r) {
    cal.affine.b(r) = c.at("b").at(static_cast<std::size_t>(r)).get<double>();
    for (int q = 0; q < 3; ++q) cal.affine.M(r, q) = c.at("M").at(static_cast<std::size_t>(r)).at(static_cast<std::size_t>(q)).get<double>();
  }
  if (!cal.affine.M.allFinite() || !cal.affine.b.allFinite()) return make_error(ErrorCode::kInvalidArgument, where + ": M and b must be finite");
  if (c.contains("frame")) {
    const json& f = c.at("frame");
    for (int r = 0; r < 3; ++r)
      for (int q = 0; q < 3; ++q)
        cal.frame.body_from_raw(r, q) = f.at("body_from_raw").at(static_cast<std::size_t>(r)).at(static_cast<std::size_t>(q)).get<double>();
    cal.frame.source = f.value("source", std::string());
    const Mat3& R = cal.frame.body_from_raw;
    if (!R.allFinite() || (R * R.transpose() - Mat3::Identity()).cwiseAbs().maxCoeff() > 1e-6 || R.determinant() < 0)
      return make_error(ErrorCode::kInvalidArgument, where + ".frame.body_from_raw: not a rotation (orthonormal, determinant +1)");
  }
  cal.raw_unit = c.at("raw_unit").get<std::string>();
  cal.calibrated_unit = c.at("calibrated_unit").get<std::string>();
  cal.normalized = c.value("normalized", false);
  cal.normalization = c.value("normalization", 1.0);
  if (c.contains("params"))
    for (const auto& [name, v] : c.at("params").items()) {
      cal.param_names.push_back(name);
      cal.params.push_back(v.get<double>());
      cal.sigma.push_back(c.contains("sigma") && c.at("sigma").contains(name) && c.at("sigma").at(name).is_number() ? c.at("sigma").at(name).get<double>() : 0.0);
    }
  const json& t = c.at("target");
  s.target = Target{t.at("value").get<double>(), t.at("unit").get<std::string>(), t.value("source", std::string()), t.value("mean_norm", 0.0)};
  if (c.contains("device")) {
    const json& d = c.at("device");
    DeviceSlot ds;
    ds.firmware = firmware_from_string(d.at("firmware").get<std::string>()).value_or(Firmware::kArduPilot);
    ds.device_id = d.at("device_id").get<std::uint32_t>();
    ds.slot = d.at("slot").get<int>();
    ds.source = d.value("source", std::string());
    s.device = ds;
  }
  // A flight fit's interference, lag and determined terms: what the exporters write as
  // COMPASS_MOT* / CAL_MAGn_*COMP.
  s.method = c.value("method", std::string());
  if (s.method == "flight") {
    FlightReport& f = s.flight.emplace();
    if (c.contains("interference") && c.at("interference").is_object()) {
      const json& i = c.at("interference");
      f.interference_source = i.at("source").get<std::string>();
      if (f.interference_source != "current" && f.interference_source != "throttle")
        return make_error(ErrorCode::kInvalidArgument, where + ".interference.source: '" + f.interference_source + "' is not current or throttle");
      for (int a = 0; a < 3; ++a) f.per_unit(a) = i.at("per_unit").at(static_cast<std::size_t>(a)).get<double>();
      if (!f.per_unit.allFinite()) return make_error(ErrorCode::kInvalidArgument, where + ".interference.per_unit must be finite");
    }
    f.lag_s = c.value("lag_s", 0.0);
    f.attitude_source = c.value("attitude_source", std::string());
    if (c.contains("determined")) f.determined = c.at("determined").get<std::vector<std::string>>();
    if (c.contains("undetermined")) f.undetermined = c.at("undetermined").get<std::vector<std::string>>();
  }
  return s;
}

}  // namespace

Expected<InputResult> result_from_json(std::string_view text) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    return make_error(ErrorCode::kFormat, std::string("not JSON: ") + e.what());
  }
  if (!j.is_object() || !j.contains("calibrations") || !j["calibrations"].is_array())
    return make_error(ErrorCode::kInvalidArgument, "not an imucal result: no 'calibrations' list");
  InputResult r;
  r.imucal_version = j.value("imucal_version", std::string(version()));
  r.input = j.value("input", std::string());
  r.format = j.value("format", std::string());
  try {
    for (std::size_t k = 0; k < j["calibrations"].size(); ++k) {
      auto s = calibration_from_json(j["calibrations"][k], k);
      if (!s) return s.error();
      r.calibrations.push_back(std::move(*s));
    }
  } catch (const json::exception& e) {
    return make_error(ErrorCode::kInvalidArgument, std::string("not an imucal result: ") + e.what());
  }
  return r;
}

std::string field_to_json(const ExpectedField& f, const GeoPosition& p, int indent) {
  json j = field_json(f);
  j["position"] = {{"lat_deg", p.lat_deg}, {"lon_deg", p.lon_deg}, {"alt_m", p.alt_m}};
  return j.dump(indent, ' ', false, json::error_handler_t::replace) + "\n";
}

std::string to_json(const InputResult& r, int indent) { return to_json(r, indent, nullptr); }

std::string to_json(const InputResult& r, int indent, bool* utf8_replaced) {
  json j;
  j["imucal_version"] = r.imucal_version;
  j["input"] = r.input;
  if (!r.combined_inputs.empty()) j["combined_inputs"] = r.combined_inputs;  // --combine
  j["format"] = r.format;
  j["warnings"] = r.warnings;
  json cals = json::array();
  for (const SensorResult& s : r.calibrations) cals.push_back(sensor_json(s));
  j["calibrations"] = cals;
  json fails = json::array();
  for (const SensorFailure& f : r.failures) {
    fails.push_back({{"sensor", std::string(to_string(f.sensor.kind))},
                     {"instance", f.sensor.instance},
                     {"error", std::string(to_string(f.error.code))},
                     {"message", f.error.message}});
    if (f.detection) fails.back()["still_detection"] = detection_json(*f.detection);
  }
  j["failures"] = fails;
  if (r.field && r.position) {
    json fj = field_json(*r.field);
    fj["source"] = r.field->model;
    fj["position"] = {{"lat_deg", r.position->lat_deg}, {"lon_deg", r.position->lon_deg},
                      {"alt_m", r.position->alt_m}, {"source", r.position->source}};
    j["field"] = fj;
  } else {
    j["field"] = {{"source", "none"},
                  {"message", "no WMM: no position given (--lat/--lon); magnetometer normalised to its mean norm"}};
  }
  if (r.dip) {
    j["dip"] = {{"mean_deg", r.dip->mean_deg}, {"spread_deg", r.dip->spread_deg}, {"poses", r.dip->poses}};
    if (r.dip->expected_deg) j["dip"]["expected_deg"] = *r.dip->expected_deg;
  }
  if (r.decal_params) {
    const DecalReport& d = *r.decal_params;
    json values = json::object(), lines = json::object();
    for (const auto& [k, v] : d.values) values[k] = v;
    for (const auto& [k, v] : d.lines) lines[k] = v;
    j["decal_params"] = {{"file", d.file}, {"vehicle", d.vehicle >= 0 ? json(d.vehicle) : json(nullptr)},
                         {"firmware", d.firmware}, {"values", values}, {"lines", lines}};
  }
  if (!r.thermal_reason.empty() || !r.thermal_refused.empty()) j["thermal"] = detail::thermal_json(r);
  if (r.compasses) j["compasses"] = detail::compasses_json(*r.compasses);
  // Non-finite numbers (a rank-deficient condition) become null rather than invalid JSON;
  // invalid UTF-8 (type_error 316 would abort) is replaced, and said so.
  if (utf8_replaced != nullptr) *utf8_replaced = false;
  try {
    return j.dump(indent) + "\n";
  } catch (const json::type_error&) {
    if (utf8_replaced != nullptr) *utf8_replaced = true;
    j["warnings"].push_back(kUtf8ReplacedWarning);
    return j.dump(indent, ' ', false, json::error_handler_t::replace) + "\n";
  }
}

}  // namespace imucal
