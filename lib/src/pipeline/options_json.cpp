// PipelineOptions from a JSON object: how the C API and Python name imucal-batch's options.

#include <nlohmann/json.hpp>

#include "imucal/pipeline.hpp"

namespace imucal {

namespace {

using Json = nlohmann::json;

Error bad(const std::string& key, const std::string& why) {
  return Error{ErrorCode::kInvalidArgument, "calibrate_file option " + key + ": " + why};
}

Expected<double> number(const Json& v, const std::string& key) {
  if (!v.is_number()) return bad(key, "expected a number, got " + v.dump());
  return v.get<double>();
}

Expected<std::string> text(const Json& v, const std::string& key) {
  if (!v.is_string()) return bad(key, "expected a string, got " + v.dump());
  return v.get<std::string>();
}

Expected<void> sensors(const Json& v, PipelineOptions* o) {
  if (!v.is_array()) return bad("sensors", "expected a list such as [\"accel\", \"mag\"]");
  for (const Json& s : v) {
    if (s == "accel") o->sensors.push_back(SensorKind::kAccel);
    else if (s == "mag") o->sensors.push_back(SensorKind::kMag);
    else return bad("sensors", s.dump() + " is not one of \"accel\", \"mag\"");
  }
  return {};
}

Expected<void> one(const std::string& key, const Json& v, PipelineOptions* o, GeoPosition* p, bool* have_lat, bool* have_lon) {
  auto set_number = [&](double* out) -> Expected<void> {
    auto x = number(v, key);
    if (!x) return x.error();
    *out = *x;
    return {};
  };
  auto set_text = [&](std::string* out) -> Expected<void> {
    auto x = text(v, key);
    if (!x) return x.error();
    *out = *x;
    return {};
  };
  if (key == "sensors") return sensors(v, o);
  if (key == "format") return set_text(&o->format);
  if (key == "accel_model") return set_text(&o->accel.model);
  if (key == "mag_model") return set_text(&o->mag.model);
  if (key == "method") {
    std::string m;
    if (auto r = set_text(&m); !r) return r;
    if (m != "auto" && m != "sphere" && m != "flight") return bad(key, "\"" + m + "\" is not one of \"auto\", \"sphere\", \"flight\"");
    o->mag_method = m;
    return {};
  }
  if (key == "lat_deg") return *have_lat = true, set_number(&p->lat_deg);
  if (key == "lon_deg") return *have_lon = true, set_number(&p->lon_deg);
  if (key == "alt_m") return set_number(&p->alt_m);
  if (key == "gravity_mps2") return o->gravity_given = true, set_number(&o->accel.gravity_mps2);
  if (key == "field_gauss") {
    double f = 0;
    if (auto r = set_number(&f); !r) return r;
    o->field_given = true;
    o->mag.field_gauss = f;
    return {};
  }
  if (key == "thermal") {
    std::string m;
    if (auto r = set_text(&m); !r) return r;
    if (m != "auto" && m != "on" && m != "off") return bad(key, "\"" + m + "\" is not one of \"auto\", \"on\", \"off\"");
    o->thermal.mode = m == "on" ? ThermalTaskOptions::Mode::kOn : m == "off" ? ThermalTaskOptions::Mode::kOff : ThermalTaskOptions::Mode::kAuto;
    return {};
  }
  if (key == "field_model") {
    std::string m;
    if (auto r = set_text(&m); !r) return r;
    auto f = field_model_from_string(m);
    if (!f) return bad(key, f.error().message);
    o->field_model = *f;
    return {};
  }
  if (key == "date") {
    std::string d;
    if (auto r = set_text(&d); !r) return r;
    auto y = parse_model_date(d);
    if (!y) return bad(key, y.error().message);
    o->position_year = p->year = *y;
    return {};
  }
  return bad(key, "unknown (known: sensors, format, accel_model, mag_model, lat_deg, lon_deg, alt_m, date, field_model, gravity_mps2, "
             "field_gauss, thermal, method)");
}

}  // namespace

Expected<PipelineOptions> pipeline_options_from_json(std::string_view json) {
  PipelineOptions o;
  if (json.empty()) return o;
  Json j = Json::parse(json, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return bad("(all)", "not a JSON object: " + std::string(json.substr(0, 80)));
  GeoPosition p;
  p.source = "user";
  bool have_lat = false, have_lon = false;
  for (const auto& [key, v] : j.items())
    if (auto r = one(key, v, &o, &p, &have_lat, &have_lon); !r) return r.error();
  if (have_lat != have_lon) return bad(have_lat ? "lat_deg" : "lon_deg", "give lat_deg and lon_deg together");
  if (have_lat) {
    if (!(std::abs(p.lat_deg) <= 90) || !(std::abs(p.lon_deg) <= 180)) return bad("lat_deg", "outside -90..90 / -180..180");
    o.position = p;
  }
  std::string why;
  if (!o.accel.is_valid(&why) || !o.mag.is_valid(&why)) return bad("(all)", why);
  return o;
}

}  // namespace imucal
