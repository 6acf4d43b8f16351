#pragma once
// imucal-batch --export-samples: a log's streams as imucal CSV, one file per sensor instance,
// the firmware's calibration undone where it was applied.

#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "imucal/imucal.hpp"
#include "imucal/pipeline.hpp"

namespace imucal::batch {



struct SampleExportOptions {
  std::string path;                        ///< FILE.csv: instance 0 there, instance n in FILE.n.csv
  bool logged = false;                     ///< write the values as logged (no decalibration)
  const ParamSet* decal_params = nullptr;  ///< --decal-params: undo these instead of the log's own
  int decal_instance = 0;
  Firmware firmware = Firmware::kPx4;      ///< of the log (which slot calibrated a stream)
  std::vector<std::string> inputs;         ///< paths no export may overwrite
};

struct SampleExportResult {
  std::vector<std::string> written;  ///< "s.csv: accel0 (sensor_combined, decalibrated: px4), gyro0, mag0"
  std::vector<std::string> notes;    ///< streams left out and why
  std::vector<std::string> errors;   ///< files that could not be written
};

/// The file instance `n` goes to: FILE.csv for 0, FILE.n.csv otherwise ("-" only for 0).
std::string instance_path(const std::string& path, int instance);

/// Writes every stream of `by_id`; `info` (may lack a stream: a CSV's) and the log's
/// `params` say which streams the firmware calibrated and with what.
SampleExportResult export_samples(const std::map<StreamKey, std::vector<Sample>>& by_id,
                                  const std::map<StreamKey, StreamInfo>& info, const ParamSet& params,
                                  const SampleExportOptions& options);

}  // namespace imucal::batch
