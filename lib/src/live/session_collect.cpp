// Collection: samples in session time, undoing the autopilot's calibration, accelerometer
// holds → feature points (duplicates refused), live fits and magnetometer coverage.

#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "detail/fit_needs.hpp"
#include "detail/hold_words.hpp"
#include "detail/robust_stats.hpp"
#include "imucal/dip.hpp"
#include "imucal/orientation.hpp"
#include "live/session_impl.hpp"

namespace imucal {
namespace {

constexpr std::size_t kMaxPending = 200000;
constexpr std::int64_t kDetectEvery_us = 250000, kMagFitEvery_us = 1000000;

double angle_deg(const Vec3& a, const Vec3& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / M_PI;
}

}  // namespace

void Session::Impl::on_sample(SensorKind kind, std::int64_t device_us, const Vec3& v, const std::string& source,
                              bool calibrated) {
  Stream& s = kind == SensorKind::kAccel ? accel : kind == SensorKind::kGyro ? gyro : mag;
  // Session time is the device's time made monotonic: a reboot restarts time_boot_ms at 0.
  bool restarted = false;
  const std::int64_t t_us = s.clock.monotonic_us(device_us, &restarted);
  if (restarted && kind == SensorKind::kAccel) {
    event("the vehicle's clock restarted (reboot?): collected data kept, streams requested again");
    if (opt.talk) {
      stream_requests = 0;
      request_streams();
    }
  }
  s.any = true;
  s.calibrated = calibrated;
  s.source = source;
  s.latest_logged = v;
  Sample smp;
  smp.t_us = t_us;
  smp.id = SensorId{kind, 0};
  smp.value = v;
  if (phase == SessionPhase::kFinished) return;
  if (!decal_ready) {
    if (pending.size() < kMaxPending) pending.push_back(smp);
    // A replayed log without a (complete) parameter list: go on with what there is.
    if (!opt.talk && pending.size() > 3000 && !params_done) params_complete("replay: using the parameters found so far");
    return;
  }
  store(smp);
}

void Session::Impl::store(const Sample& s) {
  Stream& st = s.id.kind == SensorKind::kAccel ? accel : s.id.kind == SensorKind::kGyro ? gyro : mag;
  if (s.id.kind == SensorKind::kAccel && !accel_refusal.empty()) return;
  if (s.id.kind == SensorKind::kMag && !mag_refusal.empty()) return;
  if (!st.logged.empty() && s.t_us <= st.logged.back().t_us) return;  // duplicate or reordered frame
  st.logged.push_back(s);
}

void Session::Impl::build_decal() {
  ParamSet ps = replay_params;
  for (const auto& [k, v] : params_view) ps[k] = v.value;
  if (opt.decal_params) ps = *opt.decal_params;
  const bool ap = firmware == Firmware::kArduPilot;
  // What each firmware streams (docs/live.md, step 2): the accel is always calibrated; the mag on
  // ArduPilot only. Replayed streams say it themselves.
  if (sample_replay) {
    auto cal = [&](SensorKind k) {
      const auto it = replay_calibrated.find({static_cast<int>(k), 0});
      return it != replay_calibrated.end() && it->second;  // files without stream info hold raw data
    };
    accel.calibrated = cal(SensorKind::kAccel);
    mag.calibrated = cal(SensorKind::kMag);
    gyro.calibrated = cal(SensorKind::kGyro);
  } else {
    if (!accel.any) accel.calibrated = true;
    if (!gyro.any) gyro.calibrated = true;  // SCALED_IMU and RAW_IMU carry the offsets applied
    if (!mag.any) mag.calibrated = ap;
  }
  auto get = [&](const char* n) { return ps.count(n) ? ps.at(n) : 0.0; };
  auto undo = [&](Stream& s, SensorKind kind, std::string* refusal) {
    s.decal.reset();
    refusal->clear();
    if (!s.calibrated) return;
    const char* what = kind == SensorKind::kAccel ? "accelerometer" : "magnetometer";
    if (kind == SensorKind::kAccel && get(ap ? "INS_TCAL1_ENABLE" : "TC_A_ENABLE") != 0) {
      *refusal = fmt::format("{} is set: the autopilot applies a temperature correction that streamed data cannot undo; "
                             "set it to 0, reboot, and run imucal again",
                             ap ? "INS_TCAL1_ENABLE" : "TC_A_ENABLE");
      return;
    }
    if (kind == SensorKind::kMag && ap && get("COMPASS_MOTCT") != 0) {
      *refusal = "COMPASS_MOTCT is set: motor compensation cannot be undone from streamed data; set COMPASS_MOTCT to 0 "
                 "while calibrating";
      return;
    }
    if (ps.empty()) {
      *refusal = fmt::format("the {} data is calibrated by the autopilot and no parameters arrived to undo it", what);
      return;
    }
    auto fc = firmware_calibration(ps, SensorId{kind, 0});
    if (!fc) {
      *refusal = fmt::format("cannot undo the autopilot's {} calibration: {}", what, fc.error().message);
      return;
    }
    s.decal = *fc;
  };
  undo(accel, SensorKind::kAccel, &accel_refusal);
  undo(mag, SensorKind::kMag, &mag_refusal);
  // The gyro only gives its bias here: its offsets are undone where the parameters have them.
  gyro.decal.reset();
  if (gyro.calibrated)
    if (auto fc = firmware_calibration(ps, SensorId{SensorKind::kGyro, 0})) gyro.decal = *fc;
  if (!accel_refusal.empty()) event("accelerometer refused: " + accel_refusal);
  if (!mag_refusal.empty()) event("magnetometer refused: " + mag_refusal);
  decal_ready = true;
  std::vector<Sample> p;
  p.swap(pending);
  for (const Sample& s : p) store(s);
}

AccelTaskOptions Session::Impl::accel_options() const {
  AccelTaskOptions o = opt.accel;
  if (field && o.target_source != "user") {
    o.gravity_mps2 = field->g_mps2;
    o.target_source = "normal_gravity";
  }
  o.decalibrate = accel.decal;
  return o;
}

MagTaskOptions Session::Impl::mag_options() const {
  MagTaskOptions o = opt.mag;
  if (field && o.target_source != "user") {
    o.field_gauss = field->F_gauss();
    o.target_source = field->model;
  }
  o.decalibrate = mag.decal;
  return o;
}

void Session::Impl::on_fix(const GeoFix& f) {
  gps = f;
  if (position || f.fix_type < 3 || (f.lat_deg == 0 && f.lon_deg == 0)) return;
  GeoPosition p;
  p.lat_deg = f.lat_deg, p.lon_deg = f.lon_deg, p.alt_m = f.alt_m;
  p.source = "gps:" + f.source;
  auto e = expected_field(p, opt.field_model);
  if (!e) {
    event("GPS fix gives no field: " + e.error().message);
    return;
  }
  position = p;
  field = *e;
  event(fmt::format("GPS fix {:.5f}, {:.5f}: WMM F {:.0f} nT, I {:.1f} deg, g {:.4f} m/s^2", p.lat_deg, p.lon_deg, e->F_nT,
                    e->I_deg, e->g_mps2));
}

void Session::Impl::detect(bool force) {
  if (phase != SessionPhase::kAccel || accel.logged.size() < 20) return;
  if (!force && last_detect_us >= 0 && now_us - last_detect_us < kDetectEvery_us) return;
  last_detect_us = now_us;
  if (!holds_ready) {
    StaticOptions so = opt.accel.static_options;
    so.min_hold_s = std::min(so.min_hold_s, opt.hold_s);
    holds = HoldTracker(so);
    holds_ready = true;
  }
  // Incremental: only the new samples and the run going on are looked at.
  holds.update(accel.logged, gyro.logged);
  const StaticDetection& d = holds.detection();
  for (; rejected_seen < d.rejected.size(); ++rejected_seen) {
    const RejectedHold& r = d.rejected[rejected_seen];
    const double held_s = static_cast<double>(r.t_end_us - r.t_begin_us) * 1e-6;
    if (r.reason == HoldRejection::kShort && held_s >= 0.5)
      event(detail::short_hold_event(held_s, opt.hold_s));
    else if (r.reason != HoldRejection::kShort)
      event("hold refused: " + r.why);
  }
  for (; holds_seen < d.intervals.size(); ++holds_seen) consider_hold(d.intervals[holds_seen], true);
  still = false;
  hold_progress = 0;
  holding_words.clear();
  if (const auto& open_hold = holds.open_hold()) {
    // The bar counts from the moment stillness began.
    const double held_s = static_cast<double>(open_hold->t_end_us - open_hold->t_begin_us) * 1e-6;
    still = true;
    hold_progress = std::min(1.0, held_s / opt.hold_s);
    holding_words = describe_direction(to_raw(accel, accel.logged[open_hold->last].value).normalized());
    consider_hold(*open_hold, false);
  }
}

void Session::Impl::consider_hold(const StaticInterval& iv, bool closed) {
  const double held_s = static_cast<double>(iv.t_end_us - iv.t_begin_us) * 1e-6;
  const std::span<const Sample> acc(accel.logged);
  UsedHold* used = nullptr;
  for (UsedHold& u : used_holds)
    if (iv.t_begin_us <= u.t_end_us && iv.t_end_us >= u.t_begin_us) used = &u;
  if (held_s + 1e-9 < opt.hold_s) {
    if (closed && used == nullptr && held_s >= 0.5)
      event(detail::short_hold_event(held_s, opt.hold_s));
    return;
  }
  const std::vector<StaticInterval> one{iv};
  std::vector<FeaturePoint> fp = make_feature_points(acc, one);
  if (fp.empty()) return;
  if (used != nullptr) {
    // The point was taken while the hold went on: it gets the whole hold once it is longer.
    if (fp.front().count <= used->count || used->point >= points.size()) return;
    if (angle_deg(to_raw(accel, fp.front().mean), points[used->point].raw) > opt.duplicate_deg) return;
    points[used->point].fp = fp.front();
    points[used->point].raw = to_raw(accel, fp.front().mean);
    used->t_end_us = std::max(used->t_end_us, iv.t_end_us);
    used->count = fp.front().count;
    fit_accel();
    return;
  }
  used_holds.push_back({iv.t_begin_us, iv.t_end_us, points.size(), fp.front().count});
  Point pt;
  pt.fp = fp.front();
  pt.raw = to_raw(accel, pt.fp.mean);
  const double sd = std::sqrt(pt.fp.cov.diagonal().maxCoeff() * static_cast<double>(pt.fp.count));
  if (sd > 0.3) {
    used_holds.back().point = SIZE_MAX;
    event(fmt::format("hold refused: too much vibration (sd {:.2f} m/s^2); rest the board on something still", sd));
    return;
  }
  std::string dup;
  for (std::size_t i = 0; i < points.size(); ++i)
    if (angle_deg(points[i].raw, pt.raw) < opt.duplicate_deg)
      dup = fmt::format("point {} ({})", i + 1, points[i].pose == "other" ? describe_direction(points[i].raw.normalized()) : points[i].pose);
  if (!dup.empty()) {
    used_holds.back().point = SIZE_MAX;
    event("hold refused: same orientation as " + dup + "; turn to a new pose");
    return;
  }
  pt.pose = label_pose(accel_result ? accel_result->calibration.apply(pt.raw) : pt.raw);
  points.push_back(pt);
  event(fmt::format("point {}: {}{}", points.size(), describe_direction(pt.raw.normalized()),
                    pt.pose == "other" ? std::string() : " (course pose " + pt.pose + ")"));
  fit_accel();
}

void Session::Impl::judge(SensorResult& r, std::span<const Vec3> raw, LiveFit* fit) const {
  QualityContext qc = quality_context();
  if (!field && r.calibration.sensor.kind == SensorKind::kMag && accel_result) {
    // No position: the inclination from the dip this session measured, as imucal-batch does.
    if (auto d = measure_dip(*accel_result, r, mag.logged, mag.decal ? &*mag.decal : nullptr)) qc.measured_inclination_deg = d->mean_deg - 90;
  }
  r.quality = assess(r, raw, qc);
  if (fit == nullptr) return;
  fit->valid = true;
  fit->before = r.before;
  fit->after = r.after;
  fit->unit = r.target.unit;
  fit->names.clear(), fit->values.clear(), fit->sigma.clear(), fit->units.clear();
  for (const ParamView& p : display_params(r.calibration)) {
    fit->names.push_back(p.name);
    fit->values.push_back(p.value);
    fit->sigma.push_back(p.sigma);
    fit->units.push_back(p.unit);
  }
  fit->tilt_error_deg = r.quality->tilt_error_deg;
  fit->heading_error_deg = r.quality->heading_error_deg;
  fit->verdict = r.quality->verdict;
}

QualityContext Session::Impl::quality_context() const {
  QualityContext qc;
  qc.field = field;
  qc.registry = &registry;
  return qc;
}

void Session::Impl::fit_accel() {
  accel_fit = LiveFit{};
  accel_result.reset();
  const AccelTaskOptions ao = accel_options();
  accel_fit.model = ao.model;
  accel_fit.target = fmt::format("{:.5f} m/s^2 ({})", ao.gravity_mps2, ao.target_source.empty() ? "default" : ao.target_source);
  std::vector<FeaturePoint> fps;
  std::vector<Vec3> raw;
  for (const Point& p : points) fps.push_back(p.fp), raw.push_back(p.raw);
  // What the model needs in the library's words (points and distinct orientations), never the solver's.
  if (auto m = registry.model(ao.model)) {
    if (std::string unmet = detail::unmet_fit_needs(**m, raw.size(), count_distinct_directions(raw, detail::kDistinctPose_deg));
        !unmet.empty()) {
      accel_fit.error = unmet;
      return;
    }
  }
  auto r = calibrate_accel_points(registry, fps, ao);
  if (!r) {
    accel_fit.error = r.error().message;
    return;
  }
  judge(*r, raw, &accel_fit);
  accel_result = std::move(*r);
  for (Point& p : points) p.pose = label_pose(accel_result->calibration.apply(p.raw));
}

void Session::Impl::fit_mag() {
  if (phase != SessionPhase::kMag || mag.logged.size() < 100) return;
  if (last_mag_fit_us >= 0 && now_us - last_mag_fit_us < kMagFitEvery_us) return;
  if (mag.logged.size() < mag_fit_samples + 20) return;
  last_mag_fit_us = now_us;
  mag_fit_samples = mag.logged.size();
  // A live fit on at most 3000 evenly spread samples keeps each update in milliseconds; the
  // final fit in finish() uses every sample.
  const std::size_t stride = detail::subsample_stride(mag.logged.size(), 3000);
  std::vector<Sample> sub;
  for (std::size_t i = 0; i < mag.logged.size(); i += stride) sub.push_back(mag.logged[i]);
  MagTaskOptions mo = mag_options();
  mag_fit = LiveFit{};
  mag_fit.model = mo.model;
  mag_fit.target = mo.field_gauss ? fmt::format("{:.4f} gauss ({})", *mo.field_gauss, mo.target_source) : "normalized (no position)";
  auto r = calibrate_mag(registry, sub, mo);
  if (!r) {
    mag_fit.error = r.error().message;
    mag_result.reset();
    update_coverage();
    return;
  }
  std::vector<Vec3> raw;
  raw.reserve(sub.size());
  for (const Sample& s : sub) raw.push_back(to_raw(mag, s.value));
  judge(*r, raw, &mag_fit);
  mag_advice = r->quality->advice.empty() ? std::string() : r->quality->advice.front();
  mag_result = std::move(*r);
  update_coverage();
}

void Session::Impl::update_coverage() {
  // Directions after the live fit, or about the raw centroid before there is one.
  const std::size_t stride = detail::subsample_stride(mag.logged.size(), 20000);
  Vec3 centre = Vec3::Zero();
  if (!mag_result) {
    for (const Sample& s : mag.logged) centre += to_raw(mag, s.value);
    if (!mag.logged.empty()) centre /= static_cast<double>(mag.logged.size());
  }
  std::vector<Vec3> dirs;
  for (std::size_t i = 0; i < mag.logged.size(); i += stride) {
    const Vec3 raw = to_raw(mag, mag.logged[i].value);
    dirs.push_back(mag_result ? mag_result->calibration.apply(raw) : Vec3(raw - centre));
  }
  coverage = sphere_coverage(dirs);
}

std::string Session::Impl::accel_missing() const {
  if (!accel_fit.valid) return accel_fit.error.empty() ? "no fit yet" : accel_fit.error;
  for (const double sd : accel_fit.sigma)
    if (!(std::isfinite(sd) && sd > 0)) return "some parameters are not determined yet";
  std::string need;
  if (!(accel_fit.tilt_error_deg <= opt.tilt_goal_deg) && !moving_past_patience())
    need = fmt::format("worst-case tilt error {:.3f} deg, goal {:.3f} deg", accel_fit.tilt_error_deg, opt.tilt_goal_deg);
  if (opt.require_course_poses) {
    std::string miss;
    for (const Pose& p : course_poses()) {
      bool done = false;
      for (const Point& q : points) done = done || q.pose == p.name;
      if (!done) miss += (miss.empty() ? "" : ", ") + p.name;
    }
    if (!miss.empty()) need += (need.empty() ? "" : "; ") + std::string("course poses missing: ") + miss;
  }
  return need;
}

std::string Session::Impl::mag_missing() const {
  if (!mag_fit.valid) return mag_fit.error.empty() ? "no fit yet" : mag_fit.error;
  std::string need;
  auto add = [&](const std::string& m) { need += (need.empty() ? "" : "; ") + m; };
  if (mag.logged.size() < opt.mag_min_samples) add(fmt::format("{} of {} samples", mag.logged.size(), opt.mag_min_samples));
  if (coverage.gaps_pct > opt.mag_gaps_goal_pct)
    add(fmt::format("gaps {:.0f} % (goal at most {:.0f} %)", coverage.gaps_pct, opt.mag_gaps_goal_pct));
  if (coverage.geodesic_hit < opt.mag_sections_goal)
    add(fmt::format("{} of 80 sections (goal {})", coverage.geodesic_hit, opt.mag_sections_goal));
  if (!(mag_fit.heading_error_deg <= opt.heading_goal_deg))
    add(fmt::format("worst-case heading error {:.3f} deg (goal {:.3g})", mag_fit.heading_error_deg, opt.heading_goal_deg));
  return need;
}

bool Session::Impl::moving_past_patience() const {
  if (accel.logged.empty()) return false;
  std::int64_t last_hold_us = accel.logged.front().t_us;
  for (const UsedHold& u : used_holds) last_hold_us = std::max(last_hold_us, u.t_end_us);
  if (still) return false;
  return static_cast<double>(accel.logged.back().t_us - last_hold_us) * 1e-6 >= opt.accel_patience_s;
}

bool Session::Impl::accel_complete() const { return accel_missing().empty(); }

bool Session::Impl::mag_complete() const { return mag_missing().empty(); }

}  // namespace imucal
