// A SessionSnapshot as JSON, for hosts that draw it in another language (C API, Python).

#include <nlohmann/json.hpp>

#include "imucal/session.hpp"

namespace imucal {
namespace {

using J = nlohmann::ordered_json;

J vec(const Vec3& v) { return J::array({v.x(), v.y(), v.z()}); }

J fit(const LiveFit& f) {
  J j = {{"valid", f.valid}, {"model", f.model}, {"error", f.error}, {"target", f.target},
         {"rms_before", f.before.rms}, {"rms_after", f.after.rms}, {"max_after", f.after.max},
         {"tilt_error_deg", f.tilt_error_deg}, {"heading_error_deg", f.heading_error_deg}, {"verdict", f.verdict}};
  j["unit"] = f.unit;
  J params = J::object(), sigma = J::object(), units = J::object();
  for (std::size_t i = 0; i < f.names.size(); ++i) {
    params[f.names[i]] = f.values[i];
    sigma[f.names[i]] = i < f.sigma.size() ? f.sigma[i] : 0.0;
    units[f.names[i]] = i < f.units.size() ? f.units[i] : "";
  }
  j["params"] = params;
  j["sigma"] = sigma;
  j["units"] = units;
  return j;
}

const char* write_state(WriteProgress::State s) {
  switch (s) {
    case WriteProgress::State::kIdle: return "idle";
    case WriteProgress::State::kWriting: return "writing";
    case WriteProgress::State::kVerifying: return "verifying";
    case WriteProgress::State::kDone: return "done";
    case WriteProgress::State::kFailed: return "failed";
  }
  return "?";
}

}  // namespace

std::string snapshot_to_json(const SessionSnapshot& s, int indent) {
  J j;
  j["phase"] = std::string(to_string(s.phase));
  j["status"] = s.status;
  j["instruction"] = s.instruction;
  j["link_up"] = s.link_up;
  j["firmware"] = s.firmware;
  j["firmware_version"] = s.firmware_version;
  j["mavlink_version"] = s.mavlink_version;
  j["vehicle_sysid"] = s.vehicle_sysid;
  J rates = J::object();
  for (const auto& [k, v] : s.rates_hz) rates[k] = v;
  j["rates_hz"] = rates;
  j["frames"] = s.frames;
  j["bad_crc"] = s.bad_crc;
  j["lost_frames"] = s.lost_frames;
  j["gps"] = s.gps ? J{{"lat_deg", s.gps->lat_deg}, {"lon_deg", s.gps->lon_deg}, {"alt_m", s.gps->alt_m}, {"fix_type", s.gps->fix_type}}
                   : J(nullptr);
  j["field"] = s.field ? J{{"F_nT", s.field->F_nT}, {"I_deg", s.field->I_deg}, {"D_deg", s.field->D_deg}, {"g_mps2", s.field->g_mps2},
                           {"model", s.field->model}}
                       : J(nullptr);
  j["params_received"] = s.params_received;
  j["params_total"] = s.params_total;
  j["accel_source"] = s.accel_source;
  j["mag_source"] = s.mag_source;
  j["accel_refusal"] = s.accel_refusal;
  j["mag_refusal"] = s.mag_refusal;
  j["accel_raw"] = vec(s.accel_raw);
  j["accel_cal"] = vec(s.accel_cal);
  j["mag_raw"] = vec(s.mag_raw);
  j["mag_cal"] = vec(s.mag_cal);
  j["mag_cal_unit"] = s.mag_cal_unit;
  J poses = J::array();
  for (const PoseCheck& p : s.poses) poses.push_back({{"name", p.name}, {"words", p.words}, {"done", p.done}});
  j["poses"] = poses;
  j["accel_points"] = s.accel_points;
  j["still"] = s.still;
  j["hold_progress"] = s.hold_progress;
  j["current_pose"] = s.current_pose;
  j["accel_fit"] = fit(s.accel_fit);
  j["mag_fit"] = fit(s.mag_fit);
  j["mag_cells"] = s.mag_cells;
  j["mag_gaps_pct"] = s.mag_gaps_pct;
  j["mag_sections"] = s.mag_sections;
  j["mag_samples"] = s.mag_samples;
  j["accel_complete"] = s.accel_complete;
  j["mag_complete"] = s.mag_complete;
  j["accel_progress"] = s.accel_progress;
  j["mag_progress"] = s.mag_progress;
  if (s.gyro_bias_rps) {
    const Vec3& b = *s.gyro_bias_rps;
    const Vec3& e = s.gyro_bias_sigma_rps;
    j["gyro_bias"] = {{"rps", {b.x(), b.y(), b.z()}}, {"sigma_rps", {e.x(), e.y(), e.z()}}, {"holds", s.gyro_bias_holds}};
  }
  j["advice"] = s.advice;
  j["write"] = {{"state", write_state(s.write.state)}, {"total", s.write.total}, {"written", s.write.written},
                {"verified", s.write.verified}, {"confirmed", s.write.confirmed}, {"mismatches", s.write.mismatches}, {"message", s.write.message}};
  j["events"] = s.events;
  j["events_total"] = s.events_total;
  j["elapsed_s"] = s.elapsed_s;
  return j.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);  // invalid UTF-8 must not abort
}

}  // namespace imucal
