// The session part of the C API (include/imucal/imucal.h).
#include <optional>
#include <string>

#include "capi/c_api_support.hpp"
#include "imucal/result_json.hpp"
#include "imucal/input_result.hpp"
#include "imucal/imucal.h"
#include "imucal/orientation.hpp"
#include "imucal/session.hpp"

struct imucal_session {
  std::unique_ptr<imucal::Session> session;
  std::vector<std::uint8_t> out;  // poll's borrowed buffer
  std::optional<imucal::InputResult> result;
};

namespace {

using imucal::detail::c_string;

int fail(imucal::ErrorCode code, const std::string& m, char** error) { return imucal::detail::c_fail({code, m}, error); }

void copy3(const imucal::Vec3& v, double out[3]) {
  for (int i = 0; i < 3; ++i) out[i] = v(i);
}

}  // namespace

extern "C" {

void imucal_session_options_init(imucal_session_options* o) {
  if (o == nullptr) return;
  *o = imucal_session_options{};
  o->target_sysid = -1;
  o->talk = 1;
  o->hold_s = imucal::SessionOptions{}.hold_s;
  o->imu_rate_hz = 100;
}

int imucal_session_new(const imucal_session_options* o, imucal_session** out, char** error) {
  if (o == nullptr || out == nullptr) return fail(imucal::ErrorCode::kInvalidArgument, "null pointer", error);
  imucal::SessionOptions so;
  so.target_sysid = o->target_sysid;
  so.talk = o->talk != 0;
  if (o->hold_s > 0) so.hold_s = o->hold_s;
  if (o->imu_rate_hz > 0) so.imu_rate_hz = o->imu_rate_hz;
  if (o->accel_model != nullptr) so.accel.model = o->accel_model;
  if (o->mag_model != nullptr) so.mag.model = o->mag_model;
  if (o->have_position) {
    imucal::GeoPosition p;
    p.lat_deg = o->lat_deg, p.lon_deg = o->lon_deg, p.alt_m = o->alt_m, p.source = "user";
    so.position = p;
  }
  auto* s = new imucal_session;
  for (const std::string& m : {so.accel.model, so.mag.model}) {
    if (auto x = imucal::detail::c_registry().model(m); !x) {
      delete s;
      return fail(x.error().code, x.error().message, error);
    }
  }
  s->session = std::make_unique<imucal::Session>(imucal::detail::c_registry(), so);
  *out = s;
  return 0;
}

void imucal_session_free(imucal_session* s) { delete s; }

void imucal_session_feed(imucal_session* s, const unsigned char* bytes, size_t n, long long now_us) {
  if (s == nullptr || (bytes == nullptr && n > 0)) return;
  s->session->feed(std::span<const std::uint8_t>(bytes, n), now_us);
}

const unsigned char* imucal_session_poll(imucal_session* s, long long now_us, size_t* n) {
  if (n != nullptr) *n = 0;
  if (s == nullptr) return nullptr;
  s->out = s->session->poll(now_us);
  if (n != nullptr) *n = s->out.size();
  return s->out.data();
}

void imucal_session_link(imucal_session* s, int lost, const char* why, long long now_us) {
  if (s == nullptr) return;
  const std::string w = why != nullptr ? why : "";
  if (lost) s->session->link_lost(w, now_us);
  else s->session->link_restored(w, now_us);
}

void imucal_session_snapshot(const imucal_session* s, imucal_snapshot* o) {
  if (s == nullptr || o == nullptr) return;
  const imucal::SessionSnapshot v = s->session->snapshot();
  *o = imucal_snapshot{};
  o->phase = static_cast<int>(v.phase);
  o->link_up = v.link_up;
  const std::optional<imucal::Firmware> fw = v.firmware_kind();
  o->firmware = !fw ? 0 : *fw == imucal::Firmware::kPx4 ? 1 : 2;
  o->mavlink_version = v.mavlink_version;
  o->params_received = v.params_received;
  o->params_total = v.params_total;
  o->accel_points = v.accel_points;
  for (std::size_t i = 0; i < v.poses.size() && i < 32; ++i)
    if (v.poses[i].done) o->poses_done_mask |= 1u << i;
  o->still = v.still;
  o->hold_progress = v.hold_progress;
  copy3(v.accel_raw, o->accel_raw);
  copy3(v.accel_cal, o->accel_cal);
  copy3(v.mag_raw, o->mag_raw);
  copy3(v.mag_cal, o->mag_cal);
  o->accel_rms_before = v.accel_fit.before.rms;
  o->accel_rms_after = v.accel_fit.after.rms;
  o->mag_rms_before = v.mag_fit.before.rms;
  o->mag_rms_after = v.mag_fit.after.rms;
  o->tilt_error_deg = v.accel_fit.tilt_error_deg;
  o->heading_error_deg = v.mag_fit.heading_error_deg;
  o->mag_gaps_pct = v.mag_gaps_pct;
  o->mag_sections = v.mag_sections;
  o->mag_samples = v.mag_samples;
  o->accel_complete = v.accel_complete;
  o->mag_complete = v.mag_complete;
  o->write_state = static_cast<int>(v.write.state);
  o->write_total = v.write.total;
  o->write_written = v.write.written;
  o->write_verified = v.write.verified;
}

char* imucal_session_snapshot_json(const imucal_session* s) {
  if (s == nullptr) return nullptr;
  return c_string(imucal::snapshot_to_json(s->session->snapshot(), 2));
}

void imucal_session_set_phase(imucal_session* s, int phase) {
  if (s != nullptr && phase >= 2 && phase <= 4) s->session->set_phase(static_cast<imucal::SessionPhase>(phase));
}
void imucal_session_accept(imucal_session* s) {
  if (s != nullptr) s->session->accept_phase();
}
void imucal_session_discard_last(imucal_session* s) {
  if (s != nullptr) s->session->discard_last_point();
}

char* imucal_session_finish_json(imucal_session* s) {
  if (s == nullptr) return nullptr;
  s->result = s->session->finish();
  return c_string(imucal::to_json(*s->result));
}

int imucal_session_export(imucal_session* s, const char* exporter, char** text, char** error) {
  if (s == nullptr || exporter == nullptr || text == nullptr) return fail(imucal::ErrorCode::kInvalidArgument, "null pointer", error);
  if (!s->result) return fail(imucal::ErrorCode::kInvalidArgument, "no result yet: call imucal_session_finish_json first", error);
  auto ex = imucal::detail::c_registry().exporter(exporter);
  if (!ex) return fail(ex.error().code, ex.error().message, error);
  auto t = (*ex)->render(*s->result, imucal::ExportOptions{true});
  if (!t) return fail(t.error().code, t.error().message, error);
  *text = c_string(*t);
  return 0;
}

int imucal_session_backup(imucal_session* s, char** text, char** error) {
  if (s == nullptr || text == nullptr) return fail(imucal::ErrorCode::kInvalidArgument, "null pointer", error);
  if (!s->result) return fail(imucal::ErrorCode::kInvalidArgument, "no result yet: call imucal_session_finish_json first", error);
  auto params = s->session->parameters_for(*s->result);
  if (!params) return fail(params.error().code, params.error().message, error);
  std::vector<std::string> names;
  for (const auto& [k, v] : *params) names.push_back(k);
  auto b = s->session->backup_text(names);
  if (!b) return fail(b.error().code, b.error().message, error);
  *text = c_string(*b);
  return 0;
}

int imucal_session_write(imucal_session* s, char** error) {
  if (s == nullptr) return fail(imucal::ErrorCode::kInvalidArgument, "null pointer", error);
  if (!s->result) return fail(imucal::ErrorCode::kInvalidArgument, "no result yet: call imucal_session_finish_json first", error);
  auto params = s->session->parameters_for(*s->result);
  if (!params) return fail(params.error().code, params.error().message, error);
  auto w = s->session->write_parameters(*params);
  if (!w) return fail(w.error().code, w.error().message, error);
  return 0;
}

const unsigned char* imucal_session_recording(const imucal_session* s, size_t* n) {
  if (n != nullptr) *n = 0;
  if (s == nullptr) return nullptr;
  const auto& r = s->session->recording();
  if (n != nullptr) *n = r.size();
  return r.data();
}

}  // extern "C"
