// imucal-batch --list: what a file holds, per stream, as text and JSON.

#include "batch_list.hpp"

#include <algorithm>
#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "batch_text.hpp"

namespace imucal::batch {

void list_streams(const Recording& rec, const InputResult& r, const JobOptions& options, JobResult* jr) {
  nlohmann::ordered_json j;
  j["input"] = r.input;
  j["format"] = r.format;
  j["firmware"] = rec.log_info.count("firmware") ? rec.log_info.at("firmware") : "unknown";
  nlohmann::ordered_json info = nlohmann::ordered_json::object();
  for (const auto& [k, v] : rec.log_info) info[k] = v;
  j["info"] = info;
  nlohmann::ordered_json streams = nlohmann::ordered_json::array();
  std::string& t = jr->text;
  j["version"] = rec.log_info.count("version") ? rec.log_info.at("version") : "unknown";
  // A CSV names no firmware: "firmware none", not "firmware unknown unknown".
  const std::string fw = rec.log_info.count("firmware") ? rec.log_info.at("firmware") : "none";
  const std::string fw_version = rec.log_info.count("version") ? " " + rec.log_info.at("version") : "";
  t += fmt::format("{} [{}], firmware {}{}\n", r.input, r.format, fw, fw_version);
  std::map<StreamKey, StreamSummary> all = rec.summaries;
  for (const auto& [key, v] : rec.streams) {
    StreamSummary st;
    for (const Sample& x : v) st.add(x);
    all[key] = st;
  }
  for (const auto& [key, st] : all) {
    const SensorId id{static_cast<SensorKind>(key.first), key.second};
    StreamInfo si{id, r.format, 0, 0, false};
    if (auto it = rec.info.find(key); it != rec.info.end()) si = it->second;
    const Vec3 mean = st.mean(), sd = st.sd();
    const double rate = st.rate_hz();
    streams.push_back({{"sensor", std::string(to_string(id.kind))},
                       {"instance", id.instance},
                       {"device_id", si.device_id},
                       {"source", si.source},
                       {"source_instance", si.source_instance},
                       {"count", st.count},
                       {"first_us", st.first_us},
                       {"last_us", st.last_us},
                       {"rate_hz", rate},
                       {"calibrated", si.calibrated},
                       {"mean", {mean.x(), mean.y(), mean.z()}},
                       {"std", {sd.x(), sd.y(), sd.z()}}});
    std::string temp;
    if (auto tt = rec.temperatures.find(key); tt != rec.temperatures.end() && !tt->second.empty()) {
      auto [lo, hi] = std::minmax_element(tt->second.begin(), tt->second.end(),
                                          [](const TemperatureReading& a, const TemperatureReading& b) { return a.temp_degc < b.temp_degc; });
      streams.back()["temperature_degc"] = {lo->temp_degc, hi->temp_degc};
      temp = fmt::format("  temperature {:.1f}..{:.1f} degC", lo->temp_degc, hi->temp_degc);
    }
    t += fmt::format("  {}{:<2} {:<22} #{:<2} dev {:<8} {:>8} samples {:>8.2f} Hz  {}  mean ({:.4g}, {:.4g}, {:.4g}){}\n",
                     to_string(id.kind), id.instance, si.source, si.source_instance, si.device_id, st.count, rate,
                     si.calibrated ? "calibrated" : "raw       ", mean.x(), mean.y(), mean.z(), temp);
  }
  j["streams"] = streams;
  nlohmann::ordered_json fixes = nlohmann::ordered_json::array();
  for (const GeoFix& f : rec.fixes)
    if (fixes.size() < 1) fixes.push_back({{"source", f.source}, {"lat_deg", f.lat_deg}, {"lon_deg", f.lon_deg}});
  j["gps_fixes"] = rec.fixes.size();
  nlohmann::ordered_json params = nlohmann::ordered_json::object();
  for (const auto& [k, v] : rec.params) params[k] = v;
  j["parameters"] = params;
  j["warnings"] = r.warnings;
  t += fmt::format("  {} parameters, {} GPS fixes\n", rec.params.size(), rec.fixes.size());
  // The flight fit's inputs: attitude (each source; the best is used), current, throttle.
  nlohmann::ordered_json flight = nlohmann::ordered_json::object();
  std::string ft;
  for (const auto& [what, n] : rec.flight_inputs) flight[what] = n, ft += fmt::format("{}{} {}", ft.empty() ? "" : ", ", what, n);
  j["flight_inputs"] = flight;
  if (!ft.empty()) t += "  flight inputs (messages): " + ft + "\n";
  t += warnings_text(r.input, r.warnings, options.verbose);
  try {
    jr->list_json = j.dump(2) + "\n";
  } catch (const nlohmann::json::type_error&) {  // invalid UTF-8 in the log's text (316) must not abort
    j["warnings"].push_back(kUtf8ReplacedWarning);
    jr->list_json = j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
    t += std::string("  warning: ") + kUtf8ReplacedWarning + "\n";
  }
}

}  // namespace imucal::batch
