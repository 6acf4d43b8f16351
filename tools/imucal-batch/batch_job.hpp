#pragma once
// One input of imucal-batch: read, calibrate each sensor, render the text table.

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "imucal/imucal.hpp"
#include "imucal/pipeline.hpp"

namespace imucal::batch {

struct JobOptions {
  std::vector<SensorKind> sensors;  // empty: every accel and mag found
  AccelTaskOptions accel;
  MagTaskOptions mag;
  ReaderOptions reader;
  std::string format;               // forced reader name, empty = detect
  std::string gyro_file;            // imu_tk: gyro samples of the same recording
  std::optional<DecalParams> decal_params;  // --decal-params, checked (and its vehicle chosen)
  int decal_instance = 0;
  bool verbose = false;
  std::optional<GeoPosition> position;  // --lat/--lon: WMM target and local gravity
  double position_year = 0;             // --date for a position taken from the log's GPS
  FieldModel field_model = FieldModel::kWmm;  // --field-model
  bool gravity_given = false;           // --gravity wins over local gravity
  bool field_given = false;             // --field-gauss wins over the WMM
  std::vector<std::string> exports;     // exporter names (px4, ardupilot)
  ExportOptions export_options;
  std::string export_dir;               // where <stem>.params goes
  bool list_only = false;               // --list: what the file holds, no calibration
  std::string export_samples;           // --export-samples FILE.csv (no calibration then)
  bool export_logged = false;           // --export-samples-as logged: no decalibration
  bool plots = false;                   // fill SensorResult::plot (--report)
  ThermalTaskOptions thermal;           // --thermal: offsets against temperature
  std::string mag_method = "auto";      // --method: sphere, flight, auto
};

struct JobResult {
  InputResult result;
  std::string text;       // table for stdout
  std::string fatal;      // the input could not be read at all
  std::vector<std::string> export_errors;
  std::vector<std::string> exported;   // files written
  std::string list_json;               // --list as JSON
  bool listed = false;                 // --list ran
  bool ok() const {
    if (listed) return fatal.empty() && export_errors.empty();
    // A still warm-up gives thermal fits and no calibration: that is a success too.
    const bool any = !result.calibrations.empty() || !result.thermal.empty();
    return fatal.empty() && result.failures.empty() && result.thermal_refused.empty() && any && export_errors.empty();
  }
};

/// `status` (may be empty) hears each stage as it starts ("reading 98 MB", "calibrating mag0").
JobResult run_job(const Registry& registry, const std::string& path, const JobOptions& options,
                  const std::function<void(const std::string&)>& status = {});

/// --combine: every input into one result (the library's calibrate_combined), exports written
/// once as <first stem>-combined.
JobResult run_combined_job(const Registry& registry, const std::vector<std::string>& paths, const JobOptions& options,
                           const std::function<void(const std::string&)>& status = {});

/// "<first input's stem>-combined": the name a combined result's files take.
std::string combined_stem(const std::vector<std::string>& paths);

}  // namespace imucal::batch
