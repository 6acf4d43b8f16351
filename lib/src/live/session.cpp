// The session's public face: construction, phases, commands, the snapshot and finish().

#include "imucal/session.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "imucal/device_slot.hpp"
#include "imucal/gyro_calibrate.hpp"
#include "imucal/orientation.hpp"
#include "imucal/pipeline.hpp"
#include "live/session_impl.hpp"

namespace imucal {

std::string_view to_string(SessionPhase p) {
  switch (p) {
    case SessionPhase::kConnecting: return "connecting";
    case SessionPhase::kParameters: return "parameters";
    case SessionPhase::kAccel: return "accelerometer";
    case SessionPhase::kMag: return "magnetometer";
    case SessionPhase::kFinished: return "finished";
  }
  return "?";
}

// Replayed logs that are not MAVLink come in as decoded samples.
class Session::Impl::SampleInput final : public SampleSink {
 public:
  explicit SampleInput(Impl& s) : s_(s) {}
  void on_stream(const StreamInfo& info) override {
    s_.replay_calibrated[{static_cast<int>(info.id.kind), info.id.instance}] = info.calibrated;
  }
  void on_sample(const Sample& x) override {
    if (x.id.instance != 0) return;
    s_.sample_replay = true;
    if (s_.phase == SessionPhase::kConnecting || s_.phase == SessionPhase::kParameters) {
      s_.phase = SessionPhase::kParameters;
      if (!s_.params_done) s_.params_complete(fmt::format("replay: {} parameters from the log", s_.replay_params.size()));
    }
    const auto it = s_.replay_calibrated.find({static_cast<int>(x.id.kind), 0});
    const bool cal = it != s_.replay_calibrated.end() && it->second;
    s_.on_sample(x.id.kind, x.t_us, x.value, "replay", cal);
  }
  void on_samples(std::span<const Sample> v) override {
    for (const Sample& x : v) on_sample(x);
  }
  void on_fix(const GeoFix& f) override { s_.on_fix(f); }
  void on_param(std::string_view name, double value) override { s_.replay_params[std::string(name)] = value; }
  void on_info(std::string_view key, std::string_view value) override {
    if (key == "firmware")
      if (const auto fw = firmware_from_string(value)) s_.firmware = *fw;
    if (key == "version") s_.firmware_version = std::string(value);
  }

 private:
  Impl& s_;
};

Session::Impl::Impl(const Registry& r, SessionOptions o) : registry(r), opt(std::move(o)), sender(opt.sysid, opt.compid) {
  parser.on_frame = [this](const mavlink::Frame& f) {
    last_frame_us = now_us;
    handle_frame(f);
  };
  sample_input = std::make_unique<SampleInput>(*this);
  if (opt.position) {
    position = opt.position;
    if (auto e = expected_field(*position, opt.field_model)) field = *e;
    else event("no field at the given position: " + e.error().message);
  }
  status = opt.talk ? "waiting for the vehicle's heartbeat" : "replaying";
}

void Session::Impl::event(const std::string& e) {
  events.push_back(e);
  ++events_total;
  while (events.size() > 8) events.pop_front();
  status = e;
}

void Session::Impl::advance_phase() {
  const SessionPhase before = phase;
  switch (phase) {
    case SessionPhase::kConnecting:
    case SessionPhase::kParameters: phase = SessionPhase::kAccel; break;
    case SessionPhase::kAccel: phase = SessionPhase::kMag; break;
    case SessionPhase::kMag:
    case SessionPhase::kFinished: phase = SessionPhase::kFinished; break;
  }
  if (phase == SessionPhase::kAccel && !accel_refusal.empty()) phase = SessionPhase::kMag;
  if (phase != before) event(fmt::format("phase: {}", to_string(phase)));
}

Session::Session(const Registry& registry, SessionOptions options) : impl_(std::make_unique<Impl>(registry, std::move(options))) {}
Session::~Session() = default;

void Session::feed(std::span<const std::uint8_t> bytes, std::int64_t now_us) {
  Impl& s = *impl_;
  s.now_us = now_us;
  if (s.start_us < 0) s.start_us = now_us;
  s.parser.feed(bytes);
}

std::vector<std::uint8_t> Session::poll(std::int64_t now_us) {
  Impl& s = *impl_;
  s.now_us = now_us;
  if (s.start_us < 0) s.start_us = now_us;
  s.link_timers();
  s.param_timers();
  s.write_timers();
  if (s.link_up || !s.opt.talk) {
    s.detect(false);
    s.fit_mag();
    if (s.phase == SessionPhase::kAccel && s.accel_complete()) {
      const bool met = s.accel_fit.tilt_error_deg <= s.opt.tilt_goal_deg;
      s.event(fmt::format("accelerometer: every parameter determined from {} points, worst-case tilt error {:.3f} deg "
                          "({} {:.3f}){}", s.points.size(), s.accel_fit.tilt_error_deg, met ? "goal" : "NOT the goal",
                          s.opt.tilt_goal_deg, met ? "" : fmt::format(": no new hold for {:.0f} s, going on", s.opt.accel_patience_s)));
      s.advance_phase();
    }
    // A replay keeps every sample to the end of the log (as imucal-batch would); live, the
    // tumble can stop once the coverage is there.
    if (s.phase == SessionPhase::kMag && s.opt.talk && s.mag_complete()) {
      s.event(fmt::format("magnetometer: coverage met (gaps {:.0f} %, {} of 80 sections), worst-case heading error {:.3f} deg",
                          s.coverage.gaps_pct, s.coverage.geodesic_hit, s.mag_fit.heading_error_deg));
      s.advance_phase();
    }
  }
  std::vector<std::uint8_t> out;
  out.swap(s.out);
  return out;
}

void Session::link_lost(const std::string& why, std::int64_t now_us) {
  impl_->now_us = now_us;
  impl_->host_link_down = true;
  impl_->event("link lost: " + why + " (collection paused, nothing lost)");
}

void Session::link_restored(const std::string& what, std::int64_t now_us) {
  impl_->now_us = now_us;
  impl_->host_link_down = false;
  impl_->event("link restored: " + what);
}

SampleSink& Session::samples() { return *impl_->sample_input; }

void Session::set_phase(SessionPhase phase) {
  Impl& s = *impl_;
  if (phase == SessionPhase::kAccel && !s.accel_refusal.empty()) {
    s.event("accelerometer refused: " + s.accel_refusal);
    return;
  }
  if (s.phase == phase || (phase != SessionPhase::kAccel && phase != SessionPhase::kMag && phase != SessionPhase::kFinished)) return;
  if (s.phase == SessionPhase::kConnecting || s.phase == SessionPhase::kParameters) {
    s.event("wait: the vehicle's parameters are not read yet");
    return;
  }
  s.phase = phase;
  s.last_mag_fit_us = -1;
  s.event(fmt::format("phase: {}", to_string(phase)));
}

void Session::accept_phase() {
  Impl& s = *impl_;
  if (s.phase == SessionPhase::kAccel || s.phase == SessionPhase::kMag) s.advance_phase();
}

void Session::discard_last_point() {
  Impl& s = *impl_;
  if (s.points.empty()) return;
  s.event(fmt::format("point {} discarded", s.points.size()));
  s.points.pop_back();
  s.fit_accel();
}

// The same stages as imucal-batch from fit on: the session's points and samples are its
// feature points and recording.
InputResult Session::finish() {
  Impl& s = *impl_;
  s.phase = SessionPhase::kFinished;
  PipelineRun run;
  run.registry = &s.registry;
  run.options.accel = s.accel_options();
  run.options.mag = s.mag_options();
  InputResult& r = run.result;
  r.imucal_version = std::string(version());
  r.input = s.opt.talk ? "mavlink" : "replay";
  r.format = "mavlink";
  r.position = s.position;
  r.field = s.field;
  if (s.field) for (const auto& w : s.field->warnings) r.warnings.push_back("field: " + w);
  const SensorId acc_id{SensorKind::kAccel, 0}, mag_id{SensorKind::kMag, 0};
  auto decal_warnings = [&](const Impl::Stream& st, const char* name) {
    if (!st.decal) return;
    r.warnings.push_back(fmt::format("{}: {} is calibrated by the autopilot; decalibrated with its parameters ({})", name,
                                     st.source, to_string(st.decal->firmware)));
    for (const auto& w : st.decal->warnings) r.warnings.push_back(std::string(name) + ": " + w);
  };
  if (!s.accel_refusal.empty()) {
    r.failures.push_back({acc_id, Error{ErrorCode::kUnsupported, s.accel_refusal}});
  } else if (s.points.empty()) {
    r.failures.push_back({acc_id, Error{ErrorCode::kInsufficientData, s.accel.logged.empty()
                                                                          ? std::string("no accelerometer data arrived")
                                                                          : std::string("no still pose was held")}});
  } else {
    decal_warnings(s.accel, "accel0");
    SensorPlan plan{acc_id, s.accel.decal, true};
    for (const Impl::Point& p : s.points) plan.points.push_back(p.fp);
    run.plans.push_back(std::move(plan));
  }
  if (!s.mag_refusal.empty()) {
    r.failures.push_back({mag_id, Error{ErrorCode::kUnsupported, s.mag_refusal}});
  } else if (s.mag.logged.size() < 100) {
    r.failures.push_back({mag_id, Error{ErrorCode::kInsufficientData,
                                        fmt::format("{} magnetometer samples: tumble the vehicle longer", s.mag.logged.size())}});
  } else {
    decal_warnings(s.mag, "mag0");
    run.plans.push_back(SensorPlan{mag_id, s.mag.decal});
    run.recording.streams[stream_key(mag_id)] = s.mag.logged;
  }
  // The vehicle's parameters give each sensor's device id (PX4 and ArduPilot match a slot to a
  // sensor by it): the session calibrates slot 0.
  run.recording.log_info["firmware"] = s.firmware ? std::string(to_string(*s.firmware)) : std::string();
  run.recording.params = s.replay_params;
  for (const auto& [name, p] : s.params_view) run.recording.params[name] = p.value;
  run.recording.stream_list = {StreamInfo{acc_id, s.accel.source, 0, 0, true}, StreamInfo{mag_id, s.mag.source, 0, 0, true}};
  stages::fit(run);
  stages::dip(run);
  stages::judge(run);
  // The gyro's bias from the same holds (its scale needs batch's rotations: --sensors gyro).
  if (!s.gyro.logged.empty()) {
    const SensorId gyro_id{SensorKind::kGyro, 0};
    auto g = gyro_bias_from_holds(s.gyro.logged, s.kept_hold_spans(), s.gyro.decal ? &*s.gyro.decal : nullptr);
    if (g) {
      r.calibrations.push_back(std::move(*g));
      run.recording.stream_list.push_back(StreamInfo{gyro_id, s.gyro.source, 0, 0, true});
    } else {
      r.warnings.push_back("gyro0: no bias: " + g.error().message);
    }
  }
  InputResult out = stages::result(run);
  if (s.firmware == Firmware::kPx4)
    out.warnings.push_back("PX4: SCALED_IMU is taken to be the sensors of calibration slot 0 (CAL_ACC0, CAL_MAG0)");
  s.event(fmt::format("finished: {} calibrated, {} failed", out.calibrations.size(), out.failures.size()));
  return out;
}

Expected<ParamSet> Session::parameters_for(const InputResult& result) const {
  const Impl& s = *impl_;
  if (!s.firmware) return make_error(ErrorCode::kInvalidArgument, "the firmware is unknown: no parameters to write");
  const std::string fw(to_string(*s.firmware));
  auto ex = s.registry.exporter(fw);
  if (!ex) return ex.error();
  auto text = (*ex)->render(result, ExportOptions{true});
  if (!text) return text.error();
  auto params = parse_param_text(*text, fw + " export");
  if (!params) return params;
  // A device id names the sensor a slot belongs to: the file keeps it, the vehicle already has it.
  for (const SensorResult& c : result.calibrations)
    if (c.device && c.device->slot >= 0) params->erase(device_id_param(c.device->firmware, c.calibration.sensor.kind, c.device->slot));
  return params;
}

namespace {

// A backup must be restorable: a non-finite old value could never be written back.
Error non_finite_error(const std::string& name, double value) {
  return Error{ErrorCode::kInvalidArgument,
               fmt::format("{}: the vehicle reports {} as its current value: refusing to change it (a backup could not "
                           "restore it; set it on the vehicle first)", name, value)};
}

}  // namespace

Expected<std::string> Session::backup_text(const std::vector<std::string>& names) const {
  const Impl& s = *impl_;
  std::string out = "# imucal backup of the vehicle's values before writing\n# Vehicle-Id Component-Id Name Value Type\n";
  for (const std::string& n : names) {
    auto it = s.params_view.find(n);
    if (it == s.params_view.end())
      return make_error(ErrorCode::kNotFound, "the vehicle did not report " + n + ": nothing to back up, refusing to write it");
    if (!std::isfinite(it->second.value)) return non_finite_error(n, it->second.value);
    // REAL32 in its shortest exact form (0.04, not 0.0399999991); integers as integers.
    const std::string v = it->second.type == 9 ? fmt::format("{}", static_cast<float>(it->second.value))
                                               : fmt::format("{:.0f}", it->second.value);
    out += fmt::format("{}\t{}\t{}\t{}\t{}\n", s.vehicle_sys, s.vehicle_comp, n, v, it->second.type);
  }
  return out;
}

Expected<void> Session::write_parameters(const ParamSet& params) {
  Impl& s = *impl_;
  using St = WriteProgress::State;
  if (!s.opt.talk) return make_error(ErrorCode::kInvalidArgument, "replaying a log: there is no vehicle to write to");
  if (!s.link_up) return make_error(ErrorCode::kIo, "the link is down: cannot write now");
  if (s.write.state == St::kWriting || s.write.state == St::kVerifying)
    return make_error(ErrorCode::kInvalidArgument, "a write is already running");
  if (params.empty()) return make_error(ErrorCode::kInvalidArgument, "nothing to write");
  s.writes.clear();
  for (const auto& [name, value] : params) {
    auto it = s.params.find(name);
    if (it == s.params.end())
      return make_error(ErrorCode::kNotFound, name + ": the vehicle has no such parameter (wrong firmware or sensor slot?)");
    if (auto v = s.params_view.find(name); v != s.params_view.end() && !std::isfinite(v->second.value))
      return non_finite_error(name, v->second.value);
    Impl::PendingWrite w;
    w.name = name;
    w.value = value;
    w.wire = mavlink::encode_param(value, it->second.wire.type, s.encoding);  // the vehicle's own type (PX4 insists)
    s.writes.push_back(w);
  }
  s.write = WriteProgress{};
  s.write.state = St::kWriting;
  s.write.total = s.writes.size();
  s.event(fmt::format("writing {} parameters", s.writes.size()));
  return {};
}

void Session::cancel_write(const std::string& why) {
  Impl& s = *impl_;
  using St = WriteProgress::State;
  if (s.write.state != St::kWriting && s.write.state != St::kVerifying) return;
  s.write.state = St::kFailed;
  s.write.message = why;
  s.event("write stopped: " + why);
}

const std::map<std::string, VehicleParam>& Session::vehicle_params() const { return impl_->params_view; }
const std::vector<std::uint8_t>& Session::recording() const { return impl_->recording; }

SessionSnapshot Session::snapshot() const {
  const Impl& s = *impl_;
  SessionSnapshot v;
  v.phase = s.phase;
  v.status = s.status;
  v.link_up = s.link_up || (!s.opt.talk && s.accel.any);
  v.firmware = s.firmware ? std::string(to_string(*s.firmware)) : std::string();
  v.firmware_version = s.firmware_version;
  v.mavlink_version = s.mavlink_version;
  v.vehicle_sysid = s.vehicle_sys;
  for (const auto& [k, hz] : s.rates_hz) v.rates_hz.emplace_back(k, hz);
  if (auto g = gyro_bias_from_holds(s.gyro.logged, s.kept_hold_spans(), s.gyro.decal ? &*s.gyro.decal : nullptr)) {
    v.gyro_bias_rps = -g->calibration.affine.b;
    v.gyro_bias_sigma_rps = Vec3(g->calibration.sigma[0], g->calibration.sigma[1], g->calibration.sigma[2]);
    v.gyro_bias_holds = g->samples_used;
  }
  v.frames = s.parser.frames;
  v.bad_crc = s.parser.bad_crc;
  v.lost_frames = s.lost_frames;
  v.gps = s.gps;
  v.field = s.field;
  v.params_received = s.params_received;
  v.params_total = s.params_total;
  auto src = [](const Impl::Stream& st) {
    if (!st.any) return std::string("none yet");
    return st.source + (st.decal ? " (decalibrated)" : st.calibrated ? " (calibrated)" : " (raw)");
  };
  v.accel_source = src(s.accel);
  v.mag_source = src(s.mag);
  v.accel_refusal = s.accel_refusal;
  v.mag_refusal = s.mag_refusal;
  v.have_accel = s.accel.any;
  v.have_mag = s.mag.any;
  if (s.accel.any) {
    v.accel_raw = s.decal_ready ? s.to_raw(s.accel, s.accel.latest_logged) : s.accel.latest_logged;
    v.accel_cal = s.accel_result ? s.accel_result->calibration.apply(v.accel_raw) : s.accel.latest_logged;
  }
  if (s.mag.any) {
    v.mag_raw = s.decal_ready ? s.to_raw(s.mag, s.mag.latest_logged) : s.mag.latest_logged;
    v.mag_cal = s.mag_result ? s.mag_result->calibration.apply(v.mag_raw) : s.mag.latest_logged;
    v.mag_cal_unit = s.mag_result ? s.mag_result->calibration.calibrated_unit : "gauss";
  }
  for (const Pose& p : course_poses()) {
    PoseCheck c{p.name, p.words, false};
    for (const Impl::Point& q : s.points) c.done = c.done || q.pose == p.name;
    v.poses.push_back(c);
  }
  v.accel_points = s.points.size();
  v.still = s.still;
  v.hold_progress = s.hold_progress;
  v.current_pose = s.holding_words;
  v.accel_fit = s.accel_fit;
  v.mag_fit = s.mag_fit;
  v.mag_cells = s.coverage.cells;
  v.mag_gaps_pct = s.coverage.gaps_pct;
  v.mag_sections = s.coverage.geodesic_hit;
  v.mag_samples = s.mag.logged.size();
  v.accel_progress = s.accel_missing();
  v.mag_progress = s.mag_missing();
  v.accel_complete = v.accel_progress.empty();
  v.mag_complete = v.mag_progress.empty();
  v.write = s.write;
  v.events.assign(s.events.begin(), s.events.end());
  v.events_total = s.events_total;
  v.elapsed_s = s.start_us >= 0 ? static_cast<double>(s.now_us - s.start_us) * 1e-6 : 0;
  // One line of instruction.
  switch (s.phase) {
    case SessionPhase::kConnecting:
      v.instruction = !s.opt.talk                  ? "replaying: waiting for data"
                      : s.opt.connect_hint.empty() ? "connect the board by USB; waiting for its heartbeat"
                                                   : s.opt.connect_hint;
      break;
    case SessionPhase::kParameters:
      v.instruction = fmt::format("reading the vehicle's parameters ({} of {})", s.params_received, s.params_total);
      break;
    case SessionPhase::kAccel: {
      std::string next;
      for (const PoseCheck& c : v.poses)
        if (!c.done && next.empty()) next = c.words;
      if (s.still && s.hold_progress < 1)
        v.instruction = fmt::format("hold still: {} ({:.0f} %)", s.holding_words, 100 * s.hold_progress);
      else if (v.accel_complete)
        v.instruction = "accelerometer determined: press a to go on to the magnetometer";
      else if (next.empty())
        v.instruction = "all course poses held; add any new pose: " + v.accel_progress;
      else
        v.instruction = "turn to: " + next + ", then hold still";
      if (!v.accel_fit.valid && !v.accel_fit.error.empty() && s.points.size() >= 4) v.advice = v.accel_fit.error;
      else if (s.accel_result && s.accel_result->quality && !s.accel_result->quality->advice.empty())
        v.advice = s.accel_result->quality->advice.front();
      break;
    }
    case SessionPhase::kMag:
      v.instruction = fmt::format("tumble slowly through every direction (gaps {:.0f} %, goal {:.0f} %)", s.coverage.gaps_pct,
                                  s.opt.mag_gaps_goal_pct);
      v.advice = s.mag_advice;
      break;
    case SessionPhase::kFinished: v.instruction = "done: s saves the result, w writes it to the vehicle"; break;
  }
  return v;
}

}  // namespace imucal
