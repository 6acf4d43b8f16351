// Stage compasses: each magnetometer's heading against the log's yaw before (as logged) and
// after (the new calibration), the flight figures of the report, and the compasses checked
// against each other and the WMM vector (judge/compass_consistency.cpp).

#include <algorithm>
#include <cmath>
#include <string>

#include "detail/robust_stats.hpp"
#include "fit/flight_mag_data.hpp"
#include "imucal/compass_check.hpp"
#include "imucal/device_slot.hpp"
#include "imucal/flight_heading.hpp"
#include "imucal/pipeline.hpp"
#include "judge/compass_match.hpp"
#include "judge/flight_heading_track.hpp"
#include "pipeline/flight_fit.hpp"
#include "pipeline/log_calibration.hpp"

namespace imucal::stages {

namespace {

constexpr std::size_t kPlotPoints = 3000;

// The new calibration on the decalibrated readings, with the flight's interference term, and
// the decalibrated readings, both turned into the body frame as the firmware turns them.
std::vector<Sample> calibrated_series(const PipelineRun& run, const SensorResult& s, std::vector<Sample>* raw_out) {
  const SensorId id = s.calibration.sensor;
  const std::vector<Sample>& v = run.recording.stream(id);
  const FirmwareCalibration* fc = run.decal_of(id);
  const bool interference = s.flight && !s.flight->interference_source.empty();
  const std::vector<CurrentSample> u = interference ? detail::load_series(run.recording, s.flight->interference_source) : std::vector<CurrentSample>{};
  detail::LoadCursor load(u);
  const bool turned = !s.calibration.frame.identity();
  const Mat3& R = s.calibration.frame.body_from_raw;
  std::vector<Sample> out;
  out.reserve(v.size());
  raw_out->reserve(v.size());
  for (const Sample& x : v) {
    Sample raw = x;
    if (fc) raw.value = fc->to_raw(x.value);
    Sample c = raw;
    c.value = s.calibration.apply(raw.value);
    // The reading was taken lag_s before its stamp (the flight fit's model): the current then.
    if (interference)
      c.value += s.flight->per_unit * load.at(static_cast<double>(x.t_us) - s.flight->lag_s * 1e6);
    if (turned) raw.value = R * raw.value, c.value = R * c.value;
    raw_out->push_back(raw);
    out.push_back(c);
  }
  return out;
}

// The field as the firmware had it in flight, read by sample (no copy of the stream). A
// calibrated stream is that already; ArduPilot's MAG, whose raw the reader recovered, gets the
// log's COMPASS_OFS*, DIA*, ODI*, SCALE* and MOT*·u back (log_calibration.hpp). empty():
// neither, and at() gives the raw readings (the "before").
class Flown {
 public:
  Flown(const PipelineRun& run, SensorId id) : v_(run.recording.stream(id)) {
    if (run.decal_of(id)) {
      as_logged_ = true;
      return;
    }
    cal_ = detail::log_mag_calibration(run, id);
    if (cal_) u_ = detail::load_series(run.recording, cal_->source);
    // No calibration known: the raw readings, turned into the body frame as the firmware would.
    if (auto f = detail::raw_frame(run, id); !cal_ && f && !f->identity()) turn_ = f->body_from_raw;
  }
  bool empty() const { return !as_logged_ && !cal_; }
  const std::vector<Sample>& stream() const { return v_; }
  /// Sample i; `load` walks the load in time order (one cursor per pass).
  Vec3 at(std::size_t i, detail::LoadCursor* load) const {
    const Sample& x = v_[i];
    if (!cal_) return turn_ ? Vec3(*turn_ * x.value) : x.value;
    Vec3 m = cal_->affine.apply(x.value);
    if (!u_.empty()) m += cal_->per_unit * load->at(static_cast<double>(x.t_us));
    return m;
  }
  detail::LoadCursor cursor() const { return detail::LoadCursor(u_); }

 private:
  const std::vector<Sample>& v_;
  bool as_logged_ = false;
  std::optional<detail::LogMagCalibration> cal_;
  std::vector<CurrentSample> u_;
  std::optional<Mat3> turn_;
};

// The log's rotation parameter of an external compass's slot: ArduPilot's COMPASS_ORIENT,
// _ORIENT2, _ORIENT3; PX4's CAL_MAGn_ROT (-1, an internal compass: none).
std::optional<int> orient_param(const ParamSet& p, std::optional<Firmware> fw, int slot) {
  if (fw != Firmware::kArduPilot && fw != Firmware::kPx4) return std::nullopt;
  const std::string name = fw == Firmware::kPx4 ? "CAL_MAG" + std::to_string(slot) + "_ROT"
                           : slot <= 0         ? "COMPASS_ORIENT"
                                               : "COMPASS_ORIENT" + std::to_string(slot + 1);
  auto it = p.find(name);
  if (it == p.end() || !std::isfinite(it->second) || it->second < 0) return std::nullopt;
  return static_cast<int>(std::lround(it->second));
}

// `cal` in the body frame (calibrated_series).
void flight_figures(const PipelineRun& run, const SensorResult& s, const Flown& logged, const std::vector<Sample>& cal,
                    const CompassReference& ref, const detail::AttitudeTrack& track, PlotData* pd) {
  const double lag_us = (s.flight ? s.flight->lag_s : 0.0) * 1e6;
  if (track.empty() || cal.empty()) return;
  const std::size_t stride = detail::subsample_stride(cal.size(), kPlotPoints);
  const bool interference = s.flight && !s.flight->interference_source.empty() && s.flight->per_unit.norm() > 0;
  const Vec3 k_body = interference ? Vec3(s.calibration.frame.body_from_raw * s.flight->per_unit) : Vec3::Zero();
  const Vec3 k_dir = interference ? Vec3(k_body.normalized()) : Vec3::Zero();
  const std::vector<CurrentSample> u = interference ? detail::load_series(run.recording, s.flight->interference_source) : std::vector<CurrentSample>{};
  std::size_t hint = 0;
  detail::LoadCursor logged_load = logged.cursor();
  for (std::size_t i = 0; i < cal.size(); i += stride) {
    const double t = static_cast<double>(cal[i].t_us) - lag_us;
    if (t < track.first_us() || t > track.last_us()) continue;
    const Vec3 e = track.at(t, &hint).conjugate() * ref.field_ned_gauss;
    const double ts = static_cast<double>(cal[i].t_us - cal.front().t_us) * 1e-6;
    pd->flight_t_s.push_back(ts);
    pd->flight_res_before.push_back((logged.at(i, &logged_load) - e).norm());
    pd->flight_res_after.push_back((cal[i].value - e).norm());
    if (interference) {
      // The field error the interference term takes out: calibrated without k·u, against e.
      const double u_t = detail::current_at(u, t);
      pd->interference_current_a.push_back(u_t);
      pd->interference_error_gauss.push_back((e - (cal[i].value - k_body * u_t)).dot(k_dir));
    }
  }
}

// Flown's readings as a series: empty when it is empty.
std::vector<Sample> as_flown(const PipelineRun& run, SensorId id) {
  const Flown f(run, id);
  if (f.empty()) return {};
  std::vector<Sample> out = f.stream();
  detail::LoadCursor load = f.cursor();
  for (std::size_t i = 0; i < out.size(); ++i) out[i].value = f.at(i, &load);
  return out;
}

// Why a fit failed, without the advice: "4 samples at 9.88 Hz, too few to calibrate" from
// "mag0 (MAG): 4 samples at 9.88 Hz, too few to calibrate: enable raw IMU logging (...)".
std::string failure_reason(const SensorFailure& f) {
  std::string m = f.error.message;
  const std::string label = sensor_name(f.sensor);
  if (m.rfind(label, 0) == 0 && m.find(": ") != std::string::npos) m = m.substr(m.find(": ") + 2);  // the stream's label
  m = m.substr(0, std::min({m.find(';'), m.find(" ("), m.find(": ")}));
  return m.empty() ? "its fit failed" : m;
}

// A compass whose fit failed: its readings as logged and decalibrated, for the check alone.
CompassInput failed_input(const PipelineRun& run, const SensorFailure& f) {
  CompassInput c;
  c.id = f.sensor;
  const FirmwareCalibration* fc = run.decal_of(f.sensor);
  c.raw = run.recording.stream(f.sensor);
  auto frame = detail::raw_frame(run, f.sensor);
  const bool turned = frame && !frame->identity();
  // Its axes unknown (how the firmware turns it): compared as logged, no rotation searched.
  if (!frame) {
    c.calibrated = as_flown(run, f.sensor);
    if (c.calibrated.empty()) c.calibrated = c.raw;
    c.raw.clear();
    c.failed = failure_reason(f);
    return c;
  }
  if (fc || turned)
    for (Sample& x : c.raw) {
      if (fc) x.value = fc->to_raw(x.value);
      if (turned) x.value = frame->body_from_raw * x.value;
    }
  c.calibrated = as_flown(run, f.sensor);
  if (c.calibrated.empty()) c.calibrated = c.raw;
  c.failed = failure_reason(f);
  return c;
}

// The firmware slot and device id: the stream's, else (ArduPilot, whose MAG instance is the
// compass slot) the instance's COMPASS_DEV_ID*.
void find_device(const Recording& rec, std::optional<Firmware> fw, CompassInput* c) {
  if (!fw) return;
  if (auto it = rec.info.find(stream_key(c->id)); it != rec.info.end()) {
    const StreamInfo& si = it->second;
    if (auto d = find_device_slot(rec.params, *fw, c->id.kind, si.device_id, si.calibrated ? log_slot(rec, si) : -1))
      c->device_id = d->device_id, c->slot = d->slot;
  }
  if (c->slot < 0 && *fw == Firmware::kArduPilot) {
    c->slot = c->id.instance;
    auto it = rec.params.find(device_id_param(*fw, SensorKind::kMag, c->slot));
    if (c->device_id == 0 && it != rec.params.end() && it->second > 0) c->device_id = static_cast<std::uint32_t>(it->second);
  }
}

// The device id of a compass: the firmware's (find_device), else the stream's own.
std::uint32_t device_of(const Recording& rec, const CompassInput& c) {
  if (c.device_id != 0) return c.device_id;
  auto it = rec.info.find(stream_key(c.id));
  return it == rec.info.end() ? 0 : it->second.device_id;
}

// One physical compass logged twice (PX4's vehicle_magnetometer beside the sensor_mag it comes
// from, same device id) is checked once: the stream calibrated here, else the one with more
// readings. Each dropped stream gets a note naming the one kept.
std::vector<std::string> one_per_device(const Recording& rec, std::vector<CompassInput>* inputs) {
  std::vector<std::string> notes;
  std::vector<CompassInput> kept;
  for (CompassInput& c : *inputs) {
    const std::uint32_t dev = device_of(rec, c);
    auto same = dev == 0 ? kept.end() : std::find_if(kept.begin(), kept.end(), [&](const CompassInput& k) { return device_of(rec, k) == dev; });
    if (same == kept.end()) {
      kept.push_back(std::move(c));
      continue;
    }
    const bool better = (c.failed.empty() && !same->failed.empty()) ||
                        (c.failed.empty() == same->failed.empty() && c.calibrated.size() > same->calibrated.size());
    if (better) std::swap(*same, c);
    notes.push_back(sensor_name(c.id) + " and " + sensor_name(same->id) + " are one compass (device id " + std::to_string(dev) +
                    "), logged twice: checked once, as " + sensor_name(same->id));
  }
  *inputs = std::move(kept);
  return notes;
}

}  // namespace

void compasses(PipelineRun& run) {
  InputResult& r = run.result;
  const Recording& rec = run.recording;
  std::optional<CompassReference> ref;
  std::optional<detail::AttitudeTrack> track;  // one for every lookup below
  if (r.field && !rec.attitude.empty()) {
    ref = CompassReference{rec.attitude, Vec3(r.field->X_nT, r.field->Y_nT, r.field->Z_nT) * 1e-5};
    track.emplace(rec.attitude);
  }
  const std::optional<Firmware> fw = rec.firmware_kind();
  std::vector<CompassInput> inputs;
  for (SensorResult& s : r.calibrations) {
    if (s.calibration.sensor.kind != SensorKind::kMag || s.calibration.calibrated_unit != "gauss") continue;
    const SensorId id = s.calibration.sensor;
    CompassInput c;
    c.id = id;
    c.calibrated = calibrated_series(run, s, &c.raw);
    if (c.calibrated.empty()) continue;
    if (!detail::raw_frame(run, id)) c.raw.clear();  // its axes unknown: no rotation to search against
    c.lag_s = s.flight ? s.flight->lag_s : 0.0;
    c.fit_rms_gauss = s.flight ? s.flight->rms_after_gauss : s.after.rms;
    find_device(rec, fw, &c);
    if (ref) {
      HeadingReport h;
      h.declination_deg = r.field->D_deg;
      const Flown flown(run, id);
      h.before_source = flown.empty() ? "raw" : "log";
      HeadingSeries before, after;
      const bool plots = s.plot.has_value();
      detail::LoadCursor load = flown.cursor();
      detail::HeadingField fields[] = {{[&](std::size_t i) { return flown.at(i, &load); }, plots ? &before : nullptr, {}},
                                       {[&](std::size_t i) { return c.calibrated[i].value; }, plots ? &after : nullptr, {}}};
      detail::headings_against_yaw(flown.stream(), fields, *track, h.declination_deg, c.lag_s, kPlotPoints);
      h.before = fields[0].stats, h.after = fields[1].stats;
      if (h.after.n > 0) s.heading = h;
      if (plots) {
        s.plot->heading_t_s = after.t_s;
        s.plot->heading_after_deg = after.heading_deg;
        s.plot->heading_log_deg = after.log_yaw_deg;
        s.plot->heading_before_deg = before.heading_deg;
        flight_figures(run, s, flown, c.calibrated, *ref, *track, &*s.plot);
      }
    }
    inputs.push_back(std::move(c));
  }
  for (const SensorFailure& f : r.failures)
    if (f.sensor.kind == SensorKind::kMag && run.options.mag.raw_unit == "gauss" && !rec.stream(f.sensor).empty()) {
      inputs.push_back(failed_input(run, f));
      find_device(rec, fw, &inputs.back());
    }
  const std::vector<std::string> twice = one_per_device(rec, &inputs);
  std::sort(inputs.begin(), inputs.end(), [](const CompassInput& a, const CompassInput& b) { return a.id.instance < b.id.instance; });
  for (CompassInput& c : inputs)
    if (auto o = orient_param(rec.params, fw, c.slot >= 0 ? c.slot : c.id.instance)) c.orient_id = *o, c.orient_known = true;
  if (inputs.size() < 2 && !(ref && inputs.size() == 1)) return;
  const std::string firmware = fw == Firmware::kArduPilot ? "ardupilot" : fw == Firmware::kPx4 ? "px4" : "";
  r.compasses = detail::check_compasses(inputs, ref, track ? &*track : nullptr, firmware);
  r.compasses->notes.insert(r.compasses->notes.begin(), twice.begin(), twice.end());
}

}  // namespace imucal::stages
