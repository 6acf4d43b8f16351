// Collection: samples in session time, undoing the autopilot's calibration, accelerometer
// holds → feature points (duplicates refused), live fits and magnetometer coverage.

#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "imucal/orientation.hpp"
#include "session/session_impl.hpp"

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
  if (s.any && device_us + s.offset_us < s.last_device_us + s.offset_us - 500000) {
    const std::int64_t last = s.last_device_us + s.offset_us;
    s.offset_us = last - device_us + 10000;
    if (kind == SensorKind::kAccel) {
      event("the vehicle's clock restarted (reboot?): collected data kept, streams requested again");
      if (opt.talk) {
        stream_requests = 0;
        request_streams();
      }
    }
  }
  s.last_device_us = device_us;
  s.any = true;
  s.calibrated = calibrated;
  s.source = source;
  s.latest_logged = v;
  Sample smp;
  smp.t_us = device_us + s.offset_us;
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
  const bool ap = firmware == "ardupilot";
  // What each firmware streams (mavlink.md §3): the accel is always calibrated; the mag on
  // ArduPilot only. Replayed streams say it themselves.
  if (sample_replay) {
    auto cal = [&](SensorKind k) {
      const auto it = replay_calibrated.find({static_cast<int>(k), 0});
      return it != replay_calibrated.end() && it->second;  // files without stream info hold raw data
    };
    accel.calibrated = cal(SensorKind::kAccel);
    mag.calibrated = cal(SensorKind::kMag);
  } else {
    if (!accel.any) accel.calibrated = true;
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
  auto e = expected_field(p);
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
  // The last two minutes: enough for the noise floor, bounded work per call.
  const std::int64_t t_end = accel.logged.back().t_us;
  auto from = std::lower_bound(accel.logged.begin(), accel.logged.end(), t_end - 120000000,
                               [](const Sample& s, std::int64_t t) { return s.t_us < t; });
  const std::span<const Sample> acc(&*from, static_cast<std::size_t>(accel.logged.end() - from));
  auto gfrom = std::lower_bound(gyro.logged.begin(), gyro.logged.end(), acc.front().t_us,
                                [](const Sample& s, std::int64_t t) { return s.t_us < t; });
  const std::span<const Sample> gy = gyro.logged.empty() ? std::span<const Sample>()
                                                         : std::span<const Sample>(gyro.logged.data() + (gfrom - gyro.logged.begin()),
                                                                                   static_cast<std::size_t>(gyro.logged.end() - gfrom));
  StaticOptions so = opt.accel.static_options;
  so.min_hold_s = std::min(so.min_hold_s, opt.hold_s);
  const StaticDetection d = detect_static(acc, gy, so);
  const double dt_us = acc.size() > 1 ? static_cast<double>(acc.back().t_us - acc.front().t_us) / static_cast<double>(acc.size() - 1) : 1e4;
  still = false;
  hold_progress = 0;
  holding_words.clear();
  for (const StaticInterval& iv : d.intervals) {
    // The detector's windows lag the newest sample by up to one window: a hold that ends
    // within that lag may still be going on.
    const double lag_us = so.window_s * 1e6 + 4 * dt_us;
    const bool current = static_cast<double>(t_end - iv.t_end_us) <= lag_us;
    const double held_s = static_cast<double>(iv.t_end_us - iv.t_begin_us) * 1e-6;
    if (current) {
      still = true;
      hold_progress = std::min(1.0, held_s / opt.hold_s);
      holding_words = describe_direction(to_raw(accel, acc[iv.last].value).normalized());
    }
    bool used = false;
    if (held_s + 1e-9 < opt.hold_s) {
      // A finished hold that was too short: say so once, so the user holds longer next time.
      for (const auto& [b, e] : short_holds) used = used || (iv.t_begin_us <= e && iv.t_end_us >= b);
      if (!current && !used && held_s >= 0.5 && static_cast<double>(t_end - iv.t_end_us) > 2 * lag_us) {
        short_holds.emplace_back(iv.t_begin_us, iv.t_end_us);
        event(fmt::format("hold too short: still for {:.1f} s of {:.1f} s; hold each pose longer", held_s, opt.hold_s));
      }
      continue;
    }
    for (const auto& [b, e] : used_holds) used = used || (iv.t_begin_us <= e && iv.t_end_us >= b);
    if (used) continue;
    used_holds.emplace_back(iv.t_begin_us, iv.t_end_us);
    const std::vector<StaticInterval> one{iv};
    std::vector<FeaturePoint> fp = make_feature_points(acc, one);
    if (fp.empty()) continue;
    Point pt;
    pt.fp = fp.front();
    pt.raw = to_raw(accel, pt.fp.mean);
    const double sd = std::sqrt(pt.fp.cov.diagonal().maxCoeff() * static_cast<double>(pt.fp.count));
    if (sd > 0.3) {
      event(fmt::format("hold refused: too much vibration (sd {:.2f} m/s^2); rest the board on something still", sd));
      continue;
    }
    std::string dup;
    for (std::size_t i = 0; i < points.size(); ++i)
      if (angle_deg(points[i].raw, pt.raw) < opt.duplicate_deg)
        dup = fmt::format("point {} ({})", i + 1, points[i].pose == "other" ? describe_direction(points[i].raw.normalized()) : points[i].pose);
    if (!dup.empty()) {
      event("hold refused: same orientation as " + dup + "; turn to a new pose");
      continue;
    }
    pt.pose = label_pose(accel_result ? accel_result->calibration.apply(pt.raw) : pt.raw);
    points.push_back(pt);
    event(fmt::format("point {}: {}{}", points.size(), describe_direction(pt.raw.normalized()),
                      pt.pose == "other" ? std::string() : " (course pose " + pt.pose + ")"));
    fit_accel();
  }
}

void Session::Impl::judge(SensorResult& r, std::span<const Vec3> raw, LiveFit* fit) const {
  r.quality = assess(r, raw, quality_context());
  if (fit == nullptr) return;
  fit->valid = true;
  fit->before = r.before;
  fit->after = r.after;
  fit->names = r.calibration.param_names;
  fit->values = r.calibration.params;
  fit->sigma = r.calibration.sigma;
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
  if (points.size() < 4) {
    accel_fit.error = fmt::format("{} of at least 6 poses held", points.size());
    return;
  }
  std::vector<FeaturePoint> fps;
  std::vector<Vec3> raw;
  for (const Point& p : points) fps.push_back(p.fp), raw.push_back(p.raw);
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
  const std::size_t stride = mag.logged.size() / 3000 + 1;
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
  const std::size_t stride = mag.logged.size() / 20000 + 1;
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

bool Session::Impl::accel_complete() const {
  if (!accel_fit.valid) return false;
  for (const Pose& p : course_poses()) {
    bool done = false;
    for (const Point& q : points) done = done || q.pose == p.name;
    if (!done) return false;
  }
  return true;
}

bool Session::Impl::mag_complete() const {
  return mag_fit.valid && mag.logged.size() >= opt.mag_min_samples && coverage.gaps_pct <= opt.mag_gaps_goal_pct &&
         coverage.geodesic_hit >= opt.mag_sections_goal;
}

}  // namespace imucal
