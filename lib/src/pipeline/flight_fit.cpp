// Stage fit's magnetometer by method: the sphere (magnitude) fit, or the flight (vector) fit
// from the log's attitude and the WMM vector, chosen in auto when the sphere is not covered.

#include "pipeline/flight_fit.hpp"

#include <cmath>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "imucal/flight_mag.hpp"
#include "fit/flight_mag_data.hpp"

namespace imucal::detail {

namespace {

Residuals magnitude_residuals(const std::vector<Sample>& mag, const Affine& a, double target) {
  Residuals r;
  double ss = 0;
  for (const Sample& s : mag) {
    const double e = a.apply(s.value).norm() - target;
    ss += e * e;
    r.max = std::max(r.max, std::abs(e));
  }
  r.n = mag.size();
  r.rms = mag.empty() ? 0 : std::sqrt(ss / static_cast<double>(mag.size()));
  return r;
}

SensorResult as_sensor_result(const FlightMagResult& f, const PipelineRun& run, const SensorPlan& plan) {
  SensorResult res;
  Calibration& c = res.calibration;
  c.sensor = plan.id;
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

}  // namespace

void undo_firmware(const Recording& rec, const FirmwareCalibration& fc, std::vector<Sample>* samples, std::vector<std::string>* notes) {
  if (fc.comp_source.empty()) {
    for (Sample& s : *samples) s.value = fc.to_raw(s.value);
    return;
  }
  // The compensation the firmware applied at each reading: the log's current or throttle then.
  std::vector<CurrentSample> u;
  if (fc.comp_source == "current") u = rec.current;
  else
    for (const ThrottleSample& t : rec.throttle) u.push_back({t.t_us, t.throttle});
  if (u.empty()) {
    notes->push_back("the firmware's " + fc.comp_source + "-based compensation is set but the log holds no " + fc.comp_source +
                     ": it is not undone");
    for (Sample& s : *samples) s.value = fc.to_raw(s.value);
    return;
  }
  for (Sample& s : *samples) s.value = fc.to_raw(s.value, current_at(u, static_cast<double>(s.t_us)));
  notes->push_back("the firmware's " + fc.comp_source + "-based compensation (" + (fc.firmware == Firmware::kPx4 ? "CAL_MAG_COMP_TYP" : "COMPASS_MOTCT") +
                   ") undone with the log's " + fc.comp_source);
}

Expected<SensorResult> fit_mag_flight(const PipelineRun& run, const SensorPlan& plan, const std::string& why) {
  const std::string name = sensor_name(plan.id);
  if (!run.result.field)
    return make_error(ErrorCode::kInsufficientData, name + ": the flight fit needs the WMM vector (no GPS fix and no --lat/--lon)");
  if (run.options.mag.raw_unit != "gauss")
    return make_error(ErrorCode::kUnsupported, name + ": the flight fit needs readings in gauss, not " + run.options.mag.raw_unit);
  std::vector<Sample> raw = run.recording.stream(plan.id);
  std::vector<std::string> notes;
  if (plan.decal) undo_firmware(run.recording, *plan.decal, &raw, &notes);
  const ExpectedField& fe = *run.result.field;
  FlightMagInput in{raw, run.recording.attitude, run.recording.current, Vec3(fe.X_nT, fe.Y_nT, fe.Z_nT) * 1e-5, run.recording.throttle};
  auto f = calibrate_mag_flight(in);
  if (!f) return make_error(f.error().code, name + ": " + f.error().message);
  SensorResult res = as_sensor_result(*f, run, plan);
  res.warnings.insert(res.warnings.end(), notes.begin(), notes.end());
  res.method_reason = why;
  Affine none;
  res.before = magnitude_residuals(raw, none, res.target.value);
  res.after = magnitude_residuals(raw, res.calibration.affine, res.target.value);
  if (plan.decal) res.autopilot = magnitude_residuals(run.recording.stream(plan.id), none, res.target.value);
  return res;
}

Expected<SensorResult> fit_mag_by_method(const PipelineRun& run, const SensorPlan& plan) {
  const std::string& method = run.options.mag_method;
  if (method == "flight") return fit_mag_flight(run, plan, "--method flight");
  MagTaskOptions mo = run.options.mag;
  mo.decalibrate = plan.decal;
  auto res = calibrate_mag(*run.registry, run.recording.stream(plan.id), mo);
  if (res) {
    res->method_reason = method == "sphere" ? "--method sphere" : "the samples cover the sphere";
    if (plan.decal && !plan.decal->comp_source.empty())
      res->warnings.push_back("the firmware's " + plan.decal->comp_source + "-based compensation is not undone by the sphere fit (the flight fit undoes it)");
    return res;
  }
  const bool coverage = res.error().message.find("cover only part of the sphere") != std::string::npos;
  if (method == "sphere" || !coverage || run.recording.attitude.empty()) return res;
  auto flight = fit_mag_flight(run, plan, "the samples cover only part of the sphere and the log holds attitude");
  // Auto wants a flight that turned: a log standing still determines the offsets alone (they
  // then absorb every error of attitude and model), which is no calibration to offer unasked.
  if (flight && flight->flight->determined.size() < 6)
    return make_error(res.error().code, res.error().message + fmt::format("; the flight fit was tried too and determines only {} (the "
                                                                          "vehicle hardly turned; --method flight forces it)",
                                                                          fmt::join(flight->flight->determined, ", ")));
  if (flight) return flight;
  return make_error(res.error().code, res.error().message + "; the flight fit was tried too: " + flight.error().message);
}

}  // namespace imucal::detail
