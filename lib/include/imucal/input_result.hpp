#pragma once
/// @file input_result.hpp
/// Everything one input gives: each sensor's result, the field, the dip.

#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "imucal/compass_check.hpp"
#include "imucal/field_model.hpp"
#include "imucal/sensor_result.hpp"
#include "imucal/thermal.hpp"

namespace imucal {

/// Angle between calibrated gravity and calibrated field over still poses (dip consistency).
struct DipReport {
  double mean_deg = 0, spread_deg = 0;  ///< mean and standard deviation over poses
  std::optional<double> expected_deg;   ///< 90 + WMM inclination, when a position is known
  std::size_t poses = 0;
};

/// The parameters a firmware calibration was undone with (`--decal-params`): where they came
/// from and each value read.
struct DecalReport {
  std::string file;                              ///< the parameter file
  int vehicle = -1;                              ///< its vehicle id used; -1: the file names none
  std::string firmware;                          ///< whose formulas: "px4" or "ardupilot"
  std::map<std::string, double> values;          ///< name → value, every parameter read
  std::map<std::string, std::size_t> lines;      ///< name → line in the file
};

/// A sensor whose thermal fit could not be made, and why.
struct ThermalRefusal {
  std::string sensor;  ///< "gyro0", "baro0"
  std::string reason;
};

/// Everything imucal-batch produces for one input file.
struct InputResult {
  std::string imucal_version;
  std::string input;    ///< path as given (--combine: the first input, the reference of the figures)
  std::vector<std::string> combined_inputs;  ///< --combine: every input pooled into this result, in order
  std::string format;   ///< reader name
  std::vector<std::string> warnings;
  std::vector<SensorResult> calibrations;
  std::vector<SensorFailure> failures;
  std::optional<GeoPosition> position;  ///< where the field came from, if known
  std::optional<ExpectedField> field;   ///< WMM and normal gravity there
  std::optional<DipReport> dip;
  std::optional<DecalReport> decal_params;  ///< when a parameter file undid a calibration
  std::vector<ThermalResult> thermal;       ///< thermal offsets (a still warm-up, or --thermal on)
  std::vector<ThermalRefusal> thermal_refused;
  std::string thermal_reason;               ///< why the thermal fit ran; empty: it did not
  std::optional<CompassReport> compasses;   ///< several compasses (or one in a flight): consistency, trust, priority, rotation
  std::vector<std::pair<std::string, double>> timings_ms;  ///< where the time went (stage or sensor, ms)
};

}  // namespace imucal
