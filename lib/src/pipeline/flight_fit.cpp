// Stage fit's magnetometer by method: the sphere (magnitude) fit, or the flight (vector) fit
// from the log's attitude and the WMM vector, chosen in auto when the sphere is not covered.

#include "pipeline/flight_fit.hpp"

#include <algorithm>
#include <cmath>
#include <Eigen/SVD>
#include <optional>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "imucal/device_slot.hpp"
#include "imucal/firmware_params.hpp"
#include "imucal/flight_mag.hpp"
#include "detail/parallel.hpp"
#include "detail/robust_stats.hpp"
#include "detail/sphere_coverage.hpp"
#include "fit/flight_mag_data.hpp"
#include "pipeline/combine_match.hpp"
#include "pipeline/log_calibration.hpp"

namespace imucal::detail {

namespace {

// |M·(raw + b) + k·u(t − lag)| − target: the flight's interference is part of its calibration.
// Millions of readings: in chunks on `threads` cores, each with its own walk through the load.
Residuals magnitude_residuals(std::span<const Sample> mag, const Affine& a, double target, const std::vector<CurrentSample>& u = {},
                              const Vec3& k = Vec3::Zero(), double lag_s = 0, unsigned threads = 1) {
  struct Part {
    double ss = 0, max = 0;
  };
  std::vector<Part> parts(std::max(1u, threads));
  const bool interference = !u.empty() && !k.isZero();
  detail::parallel_chunks(mag.size(), threads, [&](unsigned part, std::size_t from, std::size_t to) {
    Part p;  // summed here, stored once: the parts share a cache line
    LoadCursor load(u);
    for (std::size_t i = from; i < to; ++i) {
      const Sample& s = mag[i];
      Vec3 c = a.apply(s.value);
      if (interference) c += k * load.at(static_cast<double>(s.t_us) - lag_s * 1e6);
      const double e = c.norm() - target;
      p.ss += e * e;
      p.max = std::max(p.max, std::abs(e));
    }
    parts[part] = p;
  });
  Residuals r;
  double ss = 0;
  for (const Part& p : parts) ss += p.ss, r.max = std::max(r.max, p.max);
  r.n = mag.size();
  r.rms = mag.empty() ? 0 : std::sqrt(ss / static_cast<double>(mag.size()));
  return r;
}

}  // namespace

std::vector<CurrentSample> load_series(const Recording& rec, const std::string& source) {
  if (source == "current") return rec.current;
  std::vector<CurrentSample> u;
  if (source == "throttle")
    for (const ThrottleSample& t : rec.throttle) u.push_back({t.t_us, t.throttle});
  return u;
}

SensorResult flight_sensor_result(const FlightMagResult& f, const PipelineRun& run, SensorId id) {
  SensorResult res;
  Calibration& c = res.calibration;
  c.sensor = id;
  c.model = "flight_vector";
  c.solver = "ceres_huber";
  c.param_names = f.param_names;
  c.params = f.params;
  c.sigma = f.sigma;
  c.covariance = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(f.sigma.size()), static_cast<Eigen::Index>(f.sigma.size()));
  for (std::size_t i = 0; i < f.sigma.size(); ++i) c.covariance(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(i)) = f.sigma[i] * f.sigma[i];
  c.affine = f.affine;
  c.raw_unit = c.calibrated_unit = "gauss";
  const double F = run.result.field->F_gauss();
  res.target = Target{F, "gauss", run.result.field->model, 0};
  res.samples_used = f.samples_used;
  res.summary.params = f.params;
  res.summary.sigma = f.sigma;
  res.summary.covariance = c.covariance;
  res.summary.iterations = f.iterations;
  res.summary.cost_history = f.cost_history;
  res.summary.final_cost = f.cost_history.empty() ? 0 : f.cost_history.back();
  res.summary.termination = f.converged ? Termination::kConverged : Termination::kMaxIterations;
  res.summary.message = f.converged ? "converged" : "stopped at the iteration limit";
  res.warnings = f.warnings;
  FlightReport& fr = res.flight.emplace();
  fr.interference_source = f.interference_source;
  fr.per_unit = f.per_unit_gauss;
  fr.attitude_source = run.recording.attitude_source;
  fr.lag_s = f.lag_s;
  fr.determined = f.determined;
  fr.undetermined = f.undetermined;
  fr.rms_before_gauss = f.rms_before_gauss;
  fr.rms_after_gauss = f.rms_after_gauss;
  fr.dropped_fast = f.dropped_fast;
  res.method = "flight";
  return res;
}

namespace {

bool is_coverage_refusal(const Error& e) { return e.message.find("cover only part of the sphere") != std::string::npos; }

}  // namespace

Residuals flight_magnitude_residuals(std::span<const Sample> mag, const Affine& a, double target, const Recording& rec,
                                     const std::string& load_source, const Vec3& k, double lag_s, unsigned threads) {
  return magnitude_residuals(mag, a, target, load_series(rec, load_source), k, lag_s, threads);
}

void undo_firmware(const Recording& rec, const FirmwareCalibration& fc, std::vector<Sample>* samples, std::vector<std::string>* notes,
                   unsigned threads) {
  // The compensation the firmware applied at each reading: the log's current or throttle then.
  const std::vector<CurrentSample> u = load_series(rec, fc.comp_source);
  if (!fc.comp_source.empty() && u.empty())
    notes->push_back("the firmware's " + fc.comp_source + "-based compensation is set but the log holds no " + fc.comp_source +
                     ": it is not undone");
  detail::parallel_chunks(samples->size(), threads, [&](unsigned, std::size_t from, std::size_t to) {
    LoadCursor load(u);
    for (std::size_t i = from; i < to; ++i) {
      Sample& s = (*samples)[i];
      s.value = u.empty() ? fc.to_raw(s.value) : fc.to_raw(s.value, load.at(static_cast<double>(s.t_us)));
    }
  });
  if (!u.empty())
    notes->push_back("the firmware's " + fc.comp_source + "-based compensation (" + (fc.firmware == Firmware::kPx4 ? "CAL_MAG_COMP_TYP" : "COMPASS_MOTCT") +
                     ") undone with the log's " + fc.comp_source);
}

Expected<SensorResult> fit_mag_flight(const PipelineRun& run, const SensorPlan& plan, const std::string& why) {
  const std::string name = sensor_name(plan.id);
  auto frame = raw_frame(run, plan.id);
  if (!frame) return make_error(frame.error().code, name + ": " + frame.error().message);
  if (!run.result.field)
    return make_error(ErrorCode::kInsufficientData, name + ": the flight fit needs the WMM vector (no GPS fix and no --lat/--lon)");
  if (run.options.mag.raw_unit != "gauss")
    return make_error(ErrorCode::kUnsupported, name + ": the flight fit needs readings in gauss, not " + run.options.mag.raw_unit);
  const unsigned threads = run.options.mag.solver_options.threads;
  const std::vector<Sample>& logged = run.recording.stream(plan.id);
  std::vector<Sample> undone;
  std::vector<std::string> notes;
  if (plan.decal) {
    undone = logged;
    undo_firmware(run.recording, *plan.decal, &undone, &notes, threads);
  }
  const std::vector<Sample>& raw = plan.decal ? undone : logged;
  const ExpectedField& fe = *run.result.field;
  FlightMagInput in;
  in.mag = raw, in.attitude = run.recording.attitude, in.current = run.recording.current, in.throttle = run.recording.throttle;
  in.field_ned_gauss = Vec3(fe.X_nT, fe.Y_nT, fe.Z_nT) * 1e-5;
  in.body_from_raw = frame->body_from_raw;
  if (auto log_cal = log_mag_calibration(run, plan.id)) {
    in.log_calibration = log_cal->affine;
    in.log_per_unit = log_cal->per_unit;
    in.log_per_unit_source = log_cal->source;
  }
  FlightMagOptions fo;
  fo.threads = threads;
  auto f = calibrate_mag_flight(in, fo);
  if (!f) return make_error(f.error().code, name + ": " + f.error().message);
  SensorResult res = flight_sensor_result(*f, run, plan.id);
  res.calibration.frame = *frame;
  if (auto old = px4_precalibrated_note(run.recording, plan.id)) res.warnings.push_back(*old);
  res.warnings.insert(res.warnings.end(), notes.begin(), notes.end());
  res.method_reason = why;
  Affine none;
  res.before = magnitude_residuals(raw, none, res.target.value, {}, Vec3::Zero(), 0, threads);
  res.after = flight_magnitude_residuals(raw, res.calibration.affine, res.target.value, run.recording, f->interference_source,
                                         f->per_unit_gauss, f->lag_s, threads);
  if (plan.decal) res.autopilot = magnitude_residuals(logged, none, res.target.value, {}, Vec3::Zero(), 0, threads);
  return res;
}

// Auto after the sphere fit's refusal: the flight fit, when the flight turned enough.
Expected<SensorResult> flight_after_refusal(const PipelineRun& run, const SensorPlan& plan, const Error& refusal);

// The directions the field took in the body frame by the log's attitude, over the
// magnetometer's time: a cap (the refusal the sphere fit would give), or nothing.
std::optional<Error> attitude_cap(const PipelineRun& run, const SensorPlan& plan) {
  const std::vector<Sample>& mag = run.recording.stream(plan.id);
  const std::vector<AttitudeSample>& att = run.recording.attitude;
  if (att.size() < 2 || mag.empty() || !run.result.field) return std::nullopt;
  // Only an attitude that covers the readings' time says where they pointed.
  const double mag_span = static_cast<double>(mag.back().t_us - mag.front().t_us);
  const double both = static_cast<double>(std::min(mag.back().t_us, att.back().t_us) - std::max(mag.front().t_us, att.front().t_us));
  if (!(both >= 0.9 * mag_span)) return std::nullopt;
  const ExpectedField& fe = *run.result.field;
  const Vec3 field_ned(fe.X_nT, fe.Y_nT, fe.Z_nT);
  detail::SpreadSum sum;
  const std::size_t stride = detail::subsample_stride(att.size(), 20000);
  std::size_t used = 0;
  for (std::size_t i = 0; i < att.size(); i += stride) {
    if (att[i].t_us < mag.front().t_us || att[i].t_us > mag.back().t_us) continue;
    sum.add(att[i].body_to_ned.conjugate() * field_ned);
    ++used;
  }
  if (used < 100) return std::nullopt;
  const detail::DirectionSpread s = sum.spread();
  if (!s.is_cap()) return std::nullopt;
  return Error{ErrorCode::kInsufficientData,
               fmt::format("magnetometer samples cover only part of the sphere (by the log's attitude, the field's direction in the "
                           "body frame: mean direction length {:.3g}, smallest spread {:.3g}); tumble the board through all orientations",
                           s.mean_length, s.min_spread)};
}

Expected<SensorResult> fit_mag_by_method(const PipelineRun& run, const SensorPlan& plan) {
  const std::string& method = run.options.mag_method;
  if (method == "flight") return fit_mag_flight(run, plan, "--method flight");
  MagTaskOptions mo = run.options.mag;
  mo.decalibrate = plan.decal;
  const std::vector<Sample>& all = run.recording.stream(plan.id);
  // A flight whose attitude turned the field through a cap only: no sphere fit is needed to see
  // that the readings cover a cap (through millions of readings it would take seconds).
  if (method != "sphere")
    if (auto cap = attitude_cap(run, plan)) return flight_after_refusal(run, plan, *cap);
  auto res = calibrate_mag(*run.registry, all, mo);
  if (res) {
    // The fit is in the readings' axes, which the firmware turns into the body frame.
    if (auto frame = raw_frame(run, plan.id))
      res->calibration.frame = *frame;
    else
      res->warnings.push_back("how the firmware turns this compass into the body frame is not known (" + frame.error().message +
                              "): its axes are taken as the body's by the compass check, the heading and the ArduPilot export");
    if (auto old = px4_precalibrated_note(run.recording, plan.id)) res->warnings.push_back(*old);
    res->method_reason = method == "sphere" ? "--method sphere" : "the samples cover the sphere";
    if (plan.decal && !plan.decal->comp_source.empty())
      res->warnings.push_back("the firmware's " + plan.decal->comp_source + "-based compensation is not undone by the sphere fit (the flight fit undoes it)");
    return res;
  }
  if (method == "sphere" || !is_coverage_refusal(res.error()) || run.recording.attitude.empty()) return res;
  return flight_after_refusal(run, plan, res.error());
}

Expected<SensorResult> flight_after_refusal(const PipelineRun& run, const SensorPlan& plan, const Error& refusal) {
  auto flight = fit_mag_flight(run, plan, "the samples cover only part of the sphere and the log holds attitude");
  // Auto wants a flight that turned: a log standing still determines the offsets alone (they
  // then absorb every error of attitude and model), which is no calibration to offer unasked.
  // Readings that do not follow the attitude at all (a compass mounted turned, or another
  // vehicle's attitude) leave nothing determined for a different reason than a still vehicle.
  if (flight && flight->flight->determined.size() < 6 && flight->flight->rms_after_gauss > 0.1 * flight->target.value)
    return make_error(refusal.code, refusal.message + fmt::format("; the flight fit was tried too, and the readings do not follow the log's "
                                                                  "attitude (vector residual {:.0f} mG after the fit, {:.0f} % of the "
                                                                  "field): a compass mounted turned (see the compass check) or the wrong "
                                                                  "attitude",
                                                                  flight->flight->rms_after_gauss * 1000,
                                                                  100 * flight->flight->rms_after_gauss / flight->target.value));
  if (flight && flight->flight->determined.size() < 6)
    return make_error(refusal.code, refusal.message + fmt::format("; the flight fit was tried too and determines only {} (the "
                                                                          "vehicle hardly turned; --method flight forces it)",
                                                                          fmt::join(flight->flight->determined, ", ")));
  if (flight) return flight;
  // The sensor is named once, by the caller: not again inside the flight fit's reason.
  std::string why = flight.error().message;
  if (const std::string name = sensor_name(plan.id) + ": "; why.starts_with(name)) why.erase(0, name.size());
  return make_error(refusal.code, refusal.message + "; the flight fit was tried too: " + why);
}

}  // namespace imucal::detail
