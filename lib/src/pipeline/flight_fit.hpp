#pragma once
// The magnetometer's flight (vector) fit inside stage fit: the WMM vector of the run's position
// and date, the log's attitude and battery current, and the sphere fit's fallback in auto.

#include <optional>
#include <span>
#include <string>
#include <vector>

#include "imucal/flight_mag.hpp"
#include "imucal/pipeline.hpp"

namespace imucal::detail {

/// The firmware calibration undone from `samples` (logged → raw), with its motor/power
/// compensation at each reading's current or throttle; what was (not) undone goes to `notes`.
void undo_firmware(const Recording& rec, const FirmwareCalibration& fc, std::vector<Sample>* samples, std::vector<std::string>* notes,
                   unsigned threads = 1);

/// The load the interference follows: the battery current (A, "current") or the throttle (0..1,
/// "throttle"); empty for any other source.
std::vector<CurrentSample> load_series(const Recording& rec, const std::string& source);

/// A flight fit as a SensorResult (model flight_vector; attitude source and target from `run`).
SensorResult flight_sensor_result(const FlightMagResult& f, const PipelineRun& run, SensorId id);

/// |M·(raw + b) + k·u(t − lag)| − target over `mag`, u the flight's load ("current",
/// "throttle"; none: k ignored).
Residuals flight_magnitude_residuals(std::span<const Sample> mag, const Affine& a, double target, const Recording& rec,
                                     const std::string& load_source = "", const Vec3& k = Vec3::Zero(), double lag_s = 0,
                                     unsigned threads = 1);

/// The flight calibration of one magnetometer plan, as a SensorResult (method "flight",
/// method_reason `why`).
Expected<SensorResult> fit_mag_flight(const PipelineRun& run, const SensorPlan& plan, const std::string& why);

/// The magnetometer by options.mag_method: sphere, flight, or auto (flight when the sphere fit
/// is refused for coverage and the log holds attitude).
Expected<SensorResult> fit_mag_by_method(const PipelineRun& run, const SensorPlan& plan);

}  // namespace imucal::detail
