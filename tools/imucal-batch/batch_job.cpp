#include "batch_job.hpp"
#include "sample_export.hpp"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <chrono>
#include <filesystem>
#include <span>
#include <map>

namespace imucal::batch {

namespace {

// Keeps each sensor's samples in its own vector as they arrive (no copy, no regrouping).
// Running statistics of one stream (for --list, which keeps no samples).
struct StreamStats {
  std::size_t count = 0;
  std::int64_t first_us = 0, last_us = 0;
  Vec3 ref = Vec3::Zero(), sum = Vec3::Zero(), sq = Vec3::Zero();
  void add(const Sample& s) {
    if (count == 0) first_us = s.t_us, ref = s.value;
    last_us = s.t_us;
    const Vec3 d = s.value - ref;
    sum += d;
    sq += d.cwiseProduct(d);
    ++count;
  }
  Vec3 mean() const { return count ? Vec3(ref + sum / static_cast<double>(count)) : Vec3::Zero(); }
  Vec3 sd() const {
    if (count < 2) return Vec3::Zero();
    const Vec3 m = sum / static_cast<double>(count);
    return ((sq - static_cast<double>(count) * m.cwiseProduct(m)) / static_cast<double>(count - 1)).cwiseMax(0.0).cwiseSqrt();
  }
};

class StreamSink final : public SampleBuffer {
 public:
  using Key = std::pair<int, int>;
  explicit StreamSink(bool keep = true) : keep_(keep) {}
  void on_sample(const Sample& s) override { add(s); }
  void on_samples(std::span<const Sample> v) override {
    for (const Sample& s : v) add(s);
  }
  const std::map<Key, StreamStats>& stats() const { return stats_; }
  void on_size_hint(std::size_t n) override { hint_ = n; }
  std::map<Key, std::vector<Sample>>& by_sensor() { return streams_; }
  std::size_t count() const {
    std::size_t n = 0;
    for (const auto& [k, v] : streams_) n += v.size();
    for (const auto& [k, v] : stats_) n += v.count;
    return n;
  }

 private:
  std::vector<Sample>& stream(SensorId id) {
    const Key k{static_cast<int>(id.kind), id.instance};
    // Interleaved topics switch stream every sample: a short list beats a map lookup.
    for (auto& [key, vec] : recent_)
      if (key == k) return *vec;
    std::vector<Sample>* v = &streams_[k];
    if (v->empty() && hint_ > 0) v->reserve(hint_);
    if (recent_.size() < 16) recent_.emplace_back(k, v);
    return *v;
  }
  std::vector<std::pair<Key, std::vector<Sample>*>> recent_;
  void add(const Sample& s) {
    if (keep_) {
      stream(s.id).push_back(s);
    } else {
      const Key k{static_cast<int>(s.id.kind), s.id.instance};
      for (auto& [key, st] : recent_stats_) {
        if (key == k) {
          st->add(s);
          return;
        }
      }
      StreamStats* st = &stats_[k];
      if (recent_stats_.size() < 16) recent_stats_.emplace_back(k, st);
      st->add(s);
    }
  }
  bool keep_ = true;
  std::map<Key, StreamStats> stats_;
  std::vector<std::pair<Key, StreamStats*>> recent_stats_;
  std::map<Key, std::vector<Sample>> streams_;
  Key last_key_{-1, -1};
  std::vector<Sample>* last_ = nullptr;
  std::size_t hint_ = 0;
};

std::string sensor_name(SensorId id);
std::string warnings_text(const std::string& path, const std::vector<std::string>& w, bool verbose);

// --list and --export-samples: what a file holds, per stream.
void list_streams(const InputResult& r, const SampleBuffer& buf, const std::map<std::pair<int, int>, std::vector<Sample>>& by_id,
                  const std::map<std::pair<int, int>, StreamStats>& given_stats, const JobOptions& options, JobResult* jr) {
  nlohmann::ordered_json j;
  j["input"] = r.input;
  j["format"] = r.format;
  j["firmware"] = buf.info().count("firmware") ? buf.info().at("firmware") : "unknown";
  nlohmann::ordered_json info = nlohmann::ordered_json::object();
  for (const auto& [k, v] : buf.info()) info[k] = v;
  j["info"] = info;
  nlohmann::ordered_json streams = nlohmann::ordered_json::array();
  std::string& t = jr->text;
  j["version"] = buf.info().count("version") ? buf.info().at("version") : "unknown";
  t += fmt::format("{} [{}], firmware {} {}\n", r.input, r.format, j["firmware"].get<std::string>(), j["version"].get<std::string>());
  std::map<std::pair<int, int>, StreamStats> all = given_stats;
  for (const auto& [key, v] : by_id) {
    StreamStats st;
    for (const Sample& x : v) st.add(x);
    all[key] = st;
  }
  for (const auto& [key, st] : all) {
    const SensorId id{static_cast<SensorKind>(key.first), key.second};
    StreamInfo si{id, r.format, 0, 0, false};
    for (const StreamInfo& s : buf.streams())
      if (s.id == id) si = s;
    const Vec3 mean = st.mean(), sd = st.sd();
    const double span_s = st.count > 1 ? static_cast<double>(st.last_us - st.first_us) * 1e-6 : 0.0;
    const double rate = span_s > 0 ? static_cast<double>(st.count - 1) / span_s : 0.0;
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
    t += fmt::format("  {}{:<2} {:<22} #{:<2} dev {:<8} {:>8} samples {:>8.2f} Hz  {}  mean ({:.4g}, {:.4g}, {:.4g})\n",
                     to_string(id.kind), id.instance, si.source, si.source_instance, si.device_id, st.count, rate,
                     si.calibrated ? "calibrated" : "raw       ", mean.x(), mean.y(), mean.z());
  }
  j["streams"] = streams;
  nlohmann::ordered_json fixes = nlohmann::ordered_json::array();
  for (const GeoFix& f : buf.fixes())
    if (fixes.size() < 1) fixes.push_back({{"source", f.source}, {"lat_deg", f.lat_deg}, {"lon_deg", f.lon_deg}});
  j["gps_fixes"] = buf.fixes().size();
  nlohmann::ordered_json params = nlohmann::ordered_json::object();
  for (const auto& [k, v] : buf.params()) params[k] = v;
  j["parameters"] = params;
  j["warnings"] = r.warnings;
  t += fmt::format("  {} parameters, {} GPS fixes\n", buf.params().size(), buf.fixes().size());
  t += warnings_text(r.input, r.warnings, options.verbose);
  try {
    jr->list_json = j.dump(2) + "\n";
  } catch (const nlohmann::json::type_error&) {  // invalid UTF-8 in the log's text (316) must not abort
    j["warnings"].push_back(kUtf8ReplacedWarning);
    jr->list_json = j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
    t += std::string("  warning: ") + kUtf8ReplacedWarning + "\n";
  }
}

// A reader option given for an input of another format would be ignored silently.
std::string option_for_other_format(const ReaderOptions& o, const std::string& format) {
  auto not_for = [&](const std::string& opt, const char* want, const char* what) {
    return format == want ? std::string() : fmt::format("{} applies to {}; this input is {} (drop the option)", opt, what, format);
  };
  if (!o.mat_variable.empty()) return not_for("--var " + o.mat_variable, "mat", "MATLAB .mat files");
  if (!o.channels.empty()) return not_for("--channels", "psp", "PSP binary-logger files");
  if (o.mavlink_sysid >= 0 || o.mavlink_compid >= 0) return not_for("--sysid/--compid", "tlog", "MAVLink tlogs");
  return {};
}

std::string sensor_name(SensorId id) { return std::string(to_string(id.kind)) + std::to_string(id.instance); }

// The slot whose parameters the firmware applied to a calibrated stream of this log.
int log_slot(const SampleBuffer& buf, const StreamInfo& si) {
  const auto fw = buf.info().find("firmware");
  const Firmware f = fw != buf.info().end() && fw->second == "px4" ? Firmware::kPx4 : Firmware::kArduPilot;
  return calibrated_slot(buf.params(), f, si.id.kind, si.device_id, si.source_instance);
}

// Each calibrated sensor's firmware slot and device id, from its stream and the log's
// parameters (PX4 and ArduPilot match a slot to a sensor by device id).
void attach_devices(InputResult* r, const SampleBuffer& buf) {
  const auto fw_it = buf.info().find("firmware");
  if (fw_it == buf.info().end() || (fw_it->second != "px4" && fw_it->second != "ardupilot")) return;
  const Firmware fw = fw_it->second == "px4" ? Firmware::kPx4 : Firmware::kArduPilot;
  for (SensorResult& s : r->calibrations) {
    for (const StreamInfo& si : buf.streams()) {
      if (!(si.id == s.calibration.sensor)) continue;
      s.device = find_device_slot(buf.params(), fw, si.id.kind, si.device_id, si.calibrated ? log_slot(buf, si) : -1);
      if (s.device) s.device->source = si.source + (si.source_instance ? " #" + std::to_string(si.source_instance) : "") + ": " + s.device->source;
    }
  }
}

bool wanted(const JobOptions& o, SensorKind k) {
  if (o.sensors.empty()) return k != SensorKind::kGyro;
  return std::find(o.sensors.begin(), o.sensors.end(), k) != o.sensors.end();
}

// Impossible readings (a 1e308 between two holds) leave every stream before detection, the
// quality checks, plots and dip see them; each stream's removal is warned about.
std::map<std::pair<int, int>, RejectedReadings> reject_impossible(std::map<std::pair<int, int>, std::vector<Sample>>* by_id,
                                                                  const JobOptions& units, const JobOptions& options,
                                                                  InputResult* r) {
  std::map<std::pair<int, int>, RejectedReadings> out;
  for (auto& [k, v] : *by_id) {
    const auto kind = static_cast<SensorKind>(k.first);
    const std::string& unit = kind == SensorKind::kAccel  ? units.accel.raw_unit
                              : kind == SensorKind::kGyro ? units.accel.gyro_unit
                                                          : units.mag.raw_unit;
    RejectedReadings rr = reject_impossible_readings(&v, kind, unit);
    if (rr.count == 0) continue;
    if (wanted(options, kind == SensorKind::kGyro ? SensorKind::kAccel : kind))
      r->warnings.push_back(sensor_name(SensorId{kind, k.second}) + ": " + rr.message());
    out[k] = std::move(rr);
  }
  return out;
}

// --decal-params for sensor slot `slot`: the firmware calibration, each value read recorded
// in r->decal_params (file, vehicle, line), and a warning when the file is of another firmware
// than the log.
Expected<FirmwareCalibration> decal_from_file(const DecalParams& d, SensorId slot, const std::string& log_firmware,
                                              InputResult* r) {
  auto fc = firmware_calibration(d.params, slot);
  if (!fc) return fc;
  const std::string fw(to_string(fc->firmware));
  if (!r->decal_params) {
    r->decal_params = DecalReport{d.origin, d.vehicle, fw, {}, {}};
    if (!log_firmware.empty() && log_firmware != fw)
      r->warnings.push_back(fmt::format("--decal-params {} holds {} parameters, but this log is from {}: its calibration is undone "
                                        "with the {} formulas as asked; check that the file belongs to this vehicle",
                                        d.origin, fw == "px4" ? "PX4" : "ArduPilot", log_firmware == "px4" ? "PX4" : "ArduPilot",
                                        fw == "px4" ? "PX4" : "ArduPilot"));
  }
  for (const std::string& name : fc->used) {
    r->decal_params->values[name] = d.params.at(name);
    if (auto it = d.lines.find(name); it != d.lines.end()) r->decal_params->lines[name] = it->second;
  }
  return fc;
}

// A reader's warning about a sensor --sensors left out ("MAG is logged corrected ...",
// "mag1 (sensor_mag): ..."), which would only distract.
bool about_unwanted_sensor(const std::string& w, const JobOptions& o) {
  auto starts = [&](std::initializer_list<const char*> ps) {
    for (const char* p : ps)
      if (w.rfind(p, 0) == 0) return true;
    return false;
  };
  if (!wanted(o, SensorKind::kMag) && starts({"MAG", "mag", "sensor_mag", "vehicle_magnetometer", "COMPASS"})) return true;
  if (!wanted(o, SensorKind::kAccel) && starts({"accel", "sensor_accel", "ACC", "INS_ACC"})) return true;
  return false;
}


// Warnings after a table: the first five, all with -v.
std::string warnings_text(const std::string& path, const std::vector<std::string>& w, bool verbose) {
  if (w.empty()) return {};
  std::string t = fmt::format("  {} warning{}:\n", w.size(), w.size() == 1 ? "" : "s");
  const std::size_t show = verbose ? w.size() : std::min<std::size_t>(w.size(), 5);
  for (std::size_t i = 0; i < show; ++i) t += "    " + path + ": " + w[i] + "\n";
  if (show < w.size()) t += fmt::format("    ... {} more (-v shows all; all are in the JSON)\n", w.size() - show);
  return t;
}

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

// The report's diagnostic figures of a sensor that could not be calibrated: the raw stream
// (subsampled), the holds found and refused, and where the readings point (about the centroid
// for a magnetometer, whose offset is not known; as read for an accelerometer).
PlotData failure_plot(const std::vector<Sample>& v, const FirmwareCalibration* fc, SensorKind kind, const StaticDetection* det) {
  PlotData pd;
  pd.t0_us = v.front().t_us;
  const std::size_t stride = v.size() / 3000 + 1;
  Vec3 centre = Vec3::Zero();
  for (const Sample& x : v) centre += (fc ? fc->to_raw(x.value) : x.value) / static_cast<double>(v.size());
  for (std::size_t i = 0; i < v.size(); i += stride) {
    const Vec3 raw = fc ? fc->to_raw(v[i].value) : v[i].value;
    pd.t_s.push_back(static_cast<double>(v[i].t_us - pd.t0_us) * 1e-6);
    pd.raw.push_back(raw);
    const Vec3 d = kind == SensorKind::kMag ? Vec3(raw - centre) : raw;
    if (d.norm() > 0) pd.directions.push_back(d.normalized());
  }
  auto sec = [&](std::int64_t us) { return static_cast<double>(us - pd.t0_us) * 1e-6; };
  if (det != nullptr) {
    for (const StaticInterval& iv : det->intervals) pd.still_s.emplace_back(sec(iv.t_begin_us), sec(iv.t_end_us));
    for (const RejectedHold& h : det->rejected) pd.rejected_s.emplace_back(sec(h.t_begin_us), sec(h.t_end_us));
  }
  return pd;
}

// The table of one input: field, each calibration with its judgement, dip, files, failures,
// warnings; -v adds solver details, feature points and holds.
std::string result_text(const InputResult& r, const JobResult& jr, const JobOptions& options,
                        const std::vector<std::pair<std::string, double>>& timings) {
  std::string t = fmt::format("{} [{}]\n", r.input, r.format);
  if (r.field) {
    t += fmt::format("  field (WMM {} at {:.5f}, {:.5f}, {:.0f} m, {}): F {:.0f} nT, I {:.2f} deg, D {:.2f} deg; g {:.5f} m/s^2\n",
                     r.field->model, r.position->lat_deg, r.position->lon_deg, r.position->alt_m, r.field->date,
                     r.field->F_nT, r.field->I_deg, r.field->D_deg, r.field->g_mps2);
  } else {
    t += std::string("  field: no WMM (no position given: --lat/--lon)") +
         (wanted(options, SensorKind::kMag) ? "; magnetometer normalised to its mean norm\n" : "\n");
  }
  for (const SensorResult& s : r.calibrations) {
    t += s.brief();
    if (s.device && s.device->slot >= 0)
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
      t += fmt::format("    uncertainty: worst-case heading error {:.3g} deg (1 sigma) at inclination {:.1f} deg ({})\n",
                       q.heading_error_deg, q.inclination_deg, from);
    }
    t += "    verdict: " + q.verdict + "\n";
    for (const auto& a : q.advice) t += "    advice: " + a + "\n";
  }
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
// Figures for the HTML report: subsampled streams, holds, residuals, the g = 1 refit, and the
// diagnostic figures of each sensor that failed.
void add_plots(InputResult& r, std::map<std::pair<int, int>, std::vector<Sample>>& by_id, const Registry& registry,
               const AccelTaskOptions& accel_options, const std::function<std::optional<FirmwareCalibration>(SensorId)>& decal_of) {
  for (SensorResult& s : r.calibrations) {
    PlotData pd;
    const SensorId id = s.calibration.sensor;
    const auto it = by_id.find({static_cast<int>(id.kind), id.instance});
    const std::optional<FirmwareCalibration> fc = decal_of(id);
    if (it != by_id.end() && !it->second.empty()) {
      const auto& v = it->second;
      const std::int64_t t_first = v.front().t_us;
      const std::size_t stride = v.size() / 3000 + 1;
      Affine before;
      if (s.calibration.normalized) before.M /= s.calibration.normalization;
      const double t = s.target.value;
      for (std::size_t i = 0; i < v.size(); i += stride) {
        const Vec3 raw = fc ? fc->to_raw(v[i].value) : v[i].value;
        pd.t_s.push_back(static_cast<double>(v[i].t_us - t_first) * 1e-6);
        pd.raw.push_back(raw);
        if (id.kind == SensorKind::kMag) {
          pd.res_t_s.push_back(pd.t_s.back());
          pd.res_before.push_back(before.apply(raw).norm() - t);
          pd.res_after.push_back(s.calibration.apply(raw).norm() - t);
          if (fc) pd.res_autopilot.push_back(before.apply(v[i].value).norm() - t);
          pd.directions.push_back(s.calibration.apply(raw).normalized());
        }
      }
      if (s.detection) {
        for (const StaticInterval& iv : s.detection->intervals)
          pd.still_s.emplace_back(static_cast<double>(iv.t_begin_us - t_first) * 1e-6, static_cast<double>(iv.t_end_us - t_first) * 1e-6);
      }
      pd.t0_us = t_first;  // the report puts the feature points on this axis
    }
    if (id.kind == SensorKind::kAccel && !s.points.empty()) {
      // The analysis experiment: the same points with target 1.
      std::vector<FeaturePoint> pts;
      for (const PointReport& p : s.points) pts.push_back(p.point);
      AccelTaskOptions g1 = accel_options;
      g1.gravity_mps2 = 1.0;
      g1.decalibrate.reset();
      g1.target_source.clear();
      if (auto r1 = calibrate_accel_points(registry, pts, g1)) {
        for (const PointReport& p : r1->points) {
          pd.pitch_g1_deg.push_back(p.pitch_deg);
          pd.roll_g1_deg.push_back(p.roll_deg);
        }
      }
    }
    s.plot = std::move(pd);
  }
  // A sensor that failed: its raw stream, holds found and refused, and directions, to see why.
  for (SensorFailure& f : r.failures) {
    const auto it = by_id.find({static_cast<int>(f.sensor.kind), f.sensor.instance});
    if (it == by_id.end() || it->second.size() < 2 || f.sensor.kind == SensorKind::kGyro) continue;
    const std::optional<FirmwareCalibration> fc = decal_of(f.sensor);
    f.plot = failure_plot(it->second, fc ? &*fc : nullptr, f.sensor.kind, f.detection ? &*f.detection : nullptr);
  }
}

}  // namespace

JobResult run_job(const Registry& registry, const std::string& path, const JobOptions& options,
                  const std::function<void(const std::string&)>& status) {
  auto say = [&](const std::string& what) {
    if (status) status(what);
  };
  JobResult jr;
  using Clock = std::chrono::steady_clock;
  auto t0 = Clock::now();
  std::vector<std::pair<std::string, double>> timings;
  auto lap = [&](const std::string& what) {
    const auto t = Clock::now();
    timings.emplace_back(what, std::chrono::duration<double, std::milli>(t - t0).count());
    t0 = t;
  };
  InputResult& r = jr.result;
  r.imucal_version = std::string(version());
  r.input = path;
  // --list alone keeps running statistics only: memory stays flat whatever the log's size.
  StreamSink buf(!(options.list_only && options.export_samples.empty()));
  ReaderOptions ro = options.reader;
  if (!ro.sensor && options.sensors.size() == 1) ro.sensor = options.sensors[0];
  if (!options.sensors.empty()) {
    // Decode only what is asked for (the gyro helps hold detection, so it comes with accel).
    ro.sensors = 0;
    for (SensorKind k : options.sensors) {
      ro.sensors |= 1u << static_cast<unsigned>(k);
      if (k == SensorKind::kAccel) ro.sensors |= 1u << static_cast<unsigned>(SensorKind::kGyro);
    }
  }
  {
    std::error_code ec;
    const auto size = std::filesystem::file_size(path, ec);
    say(ec ? std::string("reading") : fmt::format("reading {:.1f} MB", static_cast<double>(size) / 1e6));
  }
  auto fmt_name = read_file(registry, path, buf, ro, options.format);
  if (!fmt_name) {
    jr.fatal = fmt_name.error().message;
    return jr;
  }
  r.format = *fmt_name;
  if (std::string why = option_for_other_format(options.reader, r.format); !why.empty()) {
    jr.fatal = path + ": " + why;
    return jr;
  }
  lap("read " + std::to_string(buf.count()) + " samples");
  for (const auto& w : buf.warnings())
    if (!about_unwanted_sensor(w, options)) r.warnings.push_back(w);
  if (buf.warning_count() > buf.warnings().size()) {
    r.warnings.push_back(fmt::format("... and {} more problems of the same kinds", buf.warning_count() - buf.warnings().size()));
  }
  if (!buf.fatal().empty()) {
    // Data before the damage is still used, but say where it stopped.
    if (buf.count() == 0 && buf.features().empty()) {
      jr.fatal = path + ": " + buf.fatal();
      return jr;
    }
    r.warnings.push_back("stopped reading: " + buf.fatal());
  }
  JobOptions opt = options;  // targets may come from the position
  std::optional<GeoPosition> where = options.position;
  if (!where && !buf.fixes().empty()) {
    // The median fix of the log's GPS (3D fixes where there are any), robust to jumps.
    std::vector<GeoFix> fx;
    for (const GeoFix& g : buf.fixes())
      if (g.fix_type >= 3) fx.push_back(g);
    if (fx.empty()) fx = buf.fixes();
    auto med = [&](auto get) {
      std::vector<double> v;
      for (const GeoFix& g : fx) v.push_back(get(g));
      std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
      return v[v.size() / 2];
    };
    GeoPosition p;
    p.lat_deg = med([](const GeoFix& g) { return g.lat_deg; });
    p.lon_deg = med([](const GeoFix& g) { return g.lon_deg; });
    p.alt_m = med([](const GeoFix& g) { return g.alt_m; });
    p.year = options.position_year;
    p.source = "gps:" + fx.front().source;
    std::size_t far = 0;
    for (const GeoFix& g : fx) {
      const double dn = (g.lat_deg - p.lat_deg) * 111320.0, de = (g.lon_deg - p.lon_deg) * 111320.0 * std::cos(p.lat_deg * M_PI / 180);
      far += std::hypot(dn, de) > 1000 ? 1 : 0;
    }
    if (far > 0) r.warnings.push_back(fmt::format("GPS jumps: {} of {} fixes lie more than 1 km from the median; the median is used", far, fx.size()));
    if (std::abs(p.lat_deg) <= 90 && std::abs(p.lon_deg) <= 360 && !(p.lat_deg == 0 && p.lon_deg == 0) && p.alt_m > -1000 && p.alt_m < 850000) {
      where = p;
    } else {
      r.warnings.push_back("GPS fixes give no usable position; no WMM");
    }
  }
  if (where) {
    auto f = expected_field(*where);
    if (!f) {
      jr.fatal = f.error().message;
      return jr;
    }
    r.position = where;
    r.field = *f;
    for (const auto& w : f->warnings) r.warnings.push_back("field: " + w);
    if (!options.gravity_given) {
      opt.accel.gravity_mps2 = f->g_mps2;
      opt.accel.target_source = "normal_gravity";
    }
    if (!options.field_given) {
      opt.mag.field_gauss = f->F_gauss();
      opt.mag.target_source = f->model;
    }
  }
  if (!where && options.position_year != 0)
    r.warnings.push_back("--date is unused: no --lat/--lon and no GPS fix in this input, so no WMM");
  std::vector<Sample> gyro_extra;
  if (!options.gyro_file.empty()) {
    SampleBuffer gb;
    ReaderOptions go = options.reader;
    go.sensor = SensorKind::kGyro;
    auto g = read_file(registry, options.gyro_file, gb, go, {});
    if (!g) {
      jr.fatal = g.error().message;
      return jr;
    }
    if (!gb.fatal().empty()) {
      jr.fatal = options.gyro_file + ": " + gb.fatal();
      return jr;
    }
    for (const Sample& s : gb.samples())
      if (s.id.kind == SensorKind::kGyro) gyro_extra.push_back(s);
  }

  // Which sensors are there.
  std::map<std::pair<int, int>, std::vector<Sample>>& by_id = buf.by_sensor();
  if (options.list_only || !options.export_samples.empty()) {
    list_streams(r, buf, by_id, buf.stats(), options, &jr);
    jr.listed = true;
    if (!options.export_samples.empty()) {
      // The samples themselves, with the firmware's calibration undone: no calibration runs.
      std::map<StreamKey, StreamInfo> info;
      for (const StreamInfo& si : buf.streams()) info[{static_cast<int>(si.id.kind), si.id.instance}] = si;
      SampleExportOptions eo;
      eo.path = options.export_samples;
      eo.logged = options.export_logged;
      eo.decal_params = options.decal_params ? &options.decal_params->params : nullptr;
      eo.decal_instance = options.decal_instance;
      eo.firmware = buf.info().count("firmware") && buf.info().at("firmware") == "px4" ? Firmware::kPx4 : Firmware::kArduPilot;
      eo.inputs = {path};
      SampleExportResult ex = export_samples(by_id, info, buf.params(), eo);
      for (const std::string& w : ex.written) jr.text += "  wrote " + w + "\n";
      for (const std::string& n : ex.notes) jr.text += "  " + n + "\n";
      for (const std::string& e : ex.errors) jr.text += "  EXPORT FAILED: " + e + "\n";
      jr.export_errors = ex.errors;
      for (const std::string& w : ex.written) jr.exported.push_back(w.substr(0, w.find(": ")));
    }
    return jr;
  }
  if (!gyro_extra.empty()) by_id[{static_cast<int>(SensorKind::kGyro), 0}] = gyro_extra;
  std::map<int, std::vector<GivenFeature>> given;
  for (const GivenFeature& g : buf.features()) given[g.id.instance].push_back(g);

  if (options.decal_params)
    for (const auto& w : options.decal_params->warnings) r.warnings.push_back("--decal-params: " + w);
  const std::string log_firmware = buf.info().count("firmware") ? buf.info().at("firmware") : "";
  auto decal_for = [&](SensorId id, std::optional<FirmwareCalibration>* out) -> bool {
    if (!options.decal_params) return true;
    auto fc = decal_from_file(*options.decal_params, SensorId{id.kind, options.decal_instance}, log_firmware, &r);
    if (!fc) {
      r.failures.push_back({id, Error{fc.error().code, "--decal-params: " + fc.error().message}});
      return false;
    }
    for (const auto& w : fc->warnings) r.warnings.push_back(sensor_name(id) + ": " + w);
    *out = *fc;
    return true;
  };

  // Raw counts (imu_tk) are not m/s^2 or gauss: say so, so that no firmware check or export
  // pretends they are.
  auto median_norm = [](const std::vector<Sample>& v) {
    std::vector<double> n;
    for (std::size_t i = 0; i < v.size(); i += v.size() / 1000 + 1) n.push_back(v[i].value.norm());
    if (n.empty()) return 0.0;
    std::nth_element(n.begin(), n.begin() + static_cast<std::ptrdiff_t>(n.size() / 2), n.end());
    return n[n.size() / 2];
  };
  for (const auto& [k, v] : by_id) {
    if (k.first == static_cast<int>(SensorKind::kAccel) && median_norm(v) > 50) opt.accel.raw_unit = "counts";
    if (k.first == static_cast<int>(SensorKind::kGyro) && median_norm(v) > 100) opt.accel.gyro_unit = "counts";
    if (k.first == static_cast<int>(SensorKind::kMag) && median_norm(v) > 20) opt.mag.raw_unit = "counts";
  }
  const auto impossible = reject_impossible(&by_id, opt, options, &r);
  std::vector<SensorId> accel_ids, mag_ids;
  // Logs: streams the firmware calibrated are used only when no raw stream of that kind
  // exists, and then decalibrated with the log's own parameters; streams too thin to
  // calibrate get a one-line reason instead of a fit.
  std::map<std::pair<int, int>, StreamInfo> info;
  for (const StreamInfo& si : buf.streams()) info[{static_cast<int>(si.id.kind), si.id.instance}] = si;
  auto has_raw = [&](SensorKind k) {
    for (const auto& [key, si] : info)
      if (key.first == static_cast<int>(k) && !si.calibrated && by_id.count(key) && by_id[key].size() >= 100) return true;
    return false;
  };
  std::map<std::pair<int, int>, std::optional<FirmwareCalibration>> log_decal;
  for (const auto& [k, v] : by_id) {
    const SensorId id{static_cast<SensorKind>(k.first), k.second};
    if (id.kind == SensorKind::kGyro) continue;
    auto it = info.find(k);
    if (it != info.end()) {
      const StreamInfo& si = it->second;
      const std::string name = sensor_name(id) + " (" + si.source + (si.source_instance ? " #" + std::to_string(si.source_instance) : "") + ")";
      if (v.size() < 100) {
        if (!wanted(options, id.kind)) continue;
        const double span = v.size() > 1 ? static_cast<double>(v.back().t_us - v.front().t_us) * 1e-6 : 0;
        const std::string hint = r.format == "ulog" ? "log " + si.source + " at full rate, see SDLOG_PROFILE"
                               : r.format == "dataflash" ? "enable raw IMU logging (INS_LOG_BAT_*, LOG_BITMASK)"
                               : r.format == "tlog" ? "stream the message faster (SET_MESSAGE_INTERVAL / SRn_RAW_SENS)"
                                                    : "record longer";
        r.failures.push_back({id, Error{ErrorCode::kInsufficientData,
                                        fmt::format("{}: {} samples at {:.3g} Hz, too few to calibrate: {}", name, v.size(),
                                                    span > 0 ? static_cast<double>(v.size() - 1) / span : 0.0, hint)}});
        continue;
      }
      if (si.calibrated) {
        if (has_raw(id.kind)) continue;  // the raw stream is calibrated instead
        if (!options.decal_params) {
          auto fc = firmware_calibration(buf.params(), SensorId{id.kind, log_slot(buf, si)});
          if (!fc) {
            if (wanted(options, id.kind))
              r.failures.push_back({id, Error{fc.error().code, name + " was calibrated by the firmware and the log's parameters "
                                                                      "cannot undo it: " + fc.error().message}});
            continue;
          }
          if (wanted(options, id.kind)) {
            r.warnings.push_back(name + ": calibrated by the firmware; decalibrated with the log's own parameters (" +
                                 std::string(to_string(fc->firmware)) + ")");
            for (const auto& w : fc->warnings) r.warnings.push_back(name + ": " + w);
          }
          log_decal[k] = *fc;
        }
      }
    }
    if (id.kind == SensorKind::kAccel) accel_ids.push_back(id);
    if (id.kind == SensorKind::kMag) mag_ids.push_back(id);
  }
  for (const auto& [inst, v] : given) {
    (void)v;
    const SensorId id{SensorKind::kAccel, inst};
    if (std::find(accel_ids.begin(), accel_ids.end(), id) == accel_ids.end()) accel_ids.push_back(id);
  }
  auto apply_log_decal = [&](SensorId id, std::optional<FirmwareCalibration>* out) {
    auto it = log_decal.find({static_cast<int>(id.kind), id.instance});
    if (it != log_decal.end() && !out->has_value()) *out = it->second;
  };

  auto record = [&](SensorId id, Expected<SensorResult> res) {
    if (res) {
      res->calibration.sensor = id;
      // What reject_impossible() took from its streams (accel: its own and the gyro's).
      auto add = [&](SensorKind k) {
        if (auto it = impossible.find({static_cast<int>(k), id.instance}); it != impossible.end()) res->rejected.push_back(it->second);
      };
      add(id.kind);
      if (id.kind == SensorKind::kAccel) add(SensorKind::kGyro);
      r.calibrations.push_back(std::move(*res));
    } else {
      r.failures.push_back({id, res.error()});
    }
    lap("calibrate " + sensor_name(id));
  };
  // The firmware calibration undone for a sensor's data, if any (--decal-params, else the log's).
  auto decal_of = [&](SensorId id) {
    std::optional<FirmwareCalibration> fc;
    if (options.decal_params) {
      auto f = firmware_calibration(options.decal_params->params, SensorId{id.kind, options.decal_instance});
      if (f) fc = *f;
    }
    apply_log_decal(id, &fc);
    return fc;
  };
  if (wanted(options, SensorKind::kAccel)) {
    for (const SensorId id : accel_ids) {
      say("calibrating " + sensor_name(id));
      AccelTaskOptions ao = opt.accel;
      if (!decal_for(id, &ao.decalibrate)) continue;
      apply_log_decal(id, &ao.decalibrate);
      Expected<SensorResult> res = make_error(ErrorCode::kInsufficientData, "");
      if (given.count(id.instance)) {
        // The source averaged the poses already (PSP channels 4–6, AccRaw.mat).
        res = calibrate_accel_points(registry, from_given(given[id.instance]), ao);
      } else {
        const auto& acc = by_id[{static_cast<int>(SensorKind::kAccel), id.instance}];
        const auto git = by_id.find({static_cast<int>(SensorKind::kGyro), id.instance});
        const std::vector<Sample> none;
        const std::vector<Sample>& gyro = git != by_id.end() ? git->second : none;
        res = calibrate_accel(registry, acc, gyro, ao);
        if (!res && (options.verbose || options.plots)) {
          // The holds found and refused say why it failed (-v, the report's diagnostic page).
          record(id, std::move(res));
          r.failures.back().detection = detect_static(acc, gyro, ao.static_options);
          continue;
        }
      }
      record(id, std::move(res));
    }
  }
  if (wanted(options, SensorKind::kMag)) {
    for (const SensorId id : mag_ids) {
      say("calibrating " + sensor_name(id));
      MagTaskOptions mo = opt.mag;
      if (!decal_for(id, &mo.decalibrate)) continue;
      apply_log_decal(id, &mo.decalibrate);
      auto res = calibrate_mag(registry, by_id[{static_cast<int>(SensorKind::kMag), id.instance}], mo);
      record(id, std::move(res));
    }
  }
  if (r.calibrations.empty() && r.failures.empty()) {
    std::string have;
    for (const auto& [k, v] : by_id)
      have += fmt::format(" {}{}({} samples)", to_string(static_cast<SensorKind>(k.first)), k.second, v.size());
    r.failures.push_back({SensorId{}, Error{ErrorCode::kInsufficientData,
                                            "nothing to calibrate: no accelerometer or magnetometer data" +
                                                (have.empty() ? std::string() : " (found" + have + ")")}});
  }

  // Dip: the angle between calibrated gravity and field in each still pose (the first
  // accelerometer and magnetometer calibrated); it gives the inclination when no position does.
  const SensorResult* acc_res = nullptr;
  const SensorResult* mag_res = nullptr;
  for (const SensorResult& s : r.calibrations) {
    if (s.calibration.sensor.kind == SensorKind::kAccel && acc_res == nullptr) acc_res = &s;
    if (s.calibration.sensor.kind == SensorKind::kMag && mag_res == nullptr) mag_res = &s;
  }
  if (acc_res != nullptr && mag_res != nullptr) {
    const SensorId mid = mag_res->calibration.sensor;
    const std::optional<FirmwareCalibration> undo = decal_of(mid);
    r.dip = measure_dip(*acc_res, *mag_res, by_id[{static_cast<int>(SensorKind::kMag), mid.instance}], undo ? &*undo : nullptr);
    if (r.dip && r.field) r.dip->expected_deg = 90 + r.field->I_deg;
  }
  // Judge each result: coverage, firmware checks, uncertainty in degrees, advice.
  QualityContext qc;
  qc.field = r.field;
  qc.registry = &registry;
  if (r.dip) qc.measured_inclination_deg = r.dip->mean_deg - 90;
  for (SensorResult& s : r.calibrations) {
    std::vector<Vec3> raw;
    if (s.calibration.sensor.kind == SensorKind::kAccel) {
      for (const PointReport& p : s.points) raw.push_back(p.point.mean);
    } else {
      const auto& v = by_id[{static_cast<int>(s.calibration.sensor.kind), s.calibration.sensor.instance}];
      const std::optional<FirmwareCalibration> fc = decal_of(s.calibration.sensor);
      raw.reserve(v.size());
      for (const Sample& x : v) raw.push_back(fc ? fc->to_raw(x.value) : x.value);
    }
    s.quality = assess(s, raw, qc);
  }
  if (options.plots) add_plots(r, by_id, registry, opt.accel, decal_of);
  attach_devices(&r, buf);
  // Firmware parameter files.
  for (const std::string& e : options.exports) {
    auto ex = registry.exporter(e);
    if (!ex) {
      jr.export_errors.push_back(ex.error().message);
      continue;
    }
    auto text = (*ex)->render(r, options.export_options);
    if (!text) {
      jr.export_errors.push_back("--export " + e + ": " + text.error().message);
      continue;
    }
    const std::string out = (std::filesystem::path(options.export_dir.empty() ? "." : options.export_dir) /
                             (std::filesystem::path(path).stem().string() + (*ex)->file_extension())).string();
    if (auto w = write_file_atomic(out, *text); !w) {
      jr.export_errors.push_back(w.error().message);
    } else {
      jr.exported.push_back(out);
    }
  }

  jr.text += result_text(r, jr, options, timings);
  return jr;
}

}  // namespace imucal::batch
