#pragma once
// imucal-batch's command line: the options as given, and what they ask for once checked.

#include <CLI/CLI.hpp>
#include <optional>
#include <string>
#include <vector>

#include "batch_job.hpp"

namespace imucal::batch {

/// Every option as the user gave it (defaults as --help shows them).
struct CliArgs {
  std::vector<std::string> inputs;
  std::string sensors, accel_model = "diag_k", mag_model = "ellipsoid", solver = "ceres_lm", robust = "none";
  std::string out_dir, json_file, mag_unit = "gauss", channels, var, format, decal_file, gyro_file, initial = "auto";
  double gravity = kStandardGravity_mps2, field_gauss = 0, robust_scale = 0, period_s = 0, min_hold_s = 1.0, window_s = 1.0;
  int jobs = 1, decal_instance = 0, decal_sysid = -1, max_iter = 200, sysid = -1, compid = -1;
  bool quiet = false, verbose = false, show_version = false, project = false, list = false, combine = false;
  std::optional<double> lat, lon;
  double alt_m = 0;
  std::string date, field_query, field_model = "wmm", report, export_samples, export_as = "raw", thermal = "auto", method = "auto";
  double thermal_block_s = 2.0;
  std::vector<std::string> exports, plugins;
};

/// Prints "imucal-batch: msg" and the --help hint; returns 2, the usage-error status.
int usage_error(const std::string& msg);

/// Declares every option of imucal-batch on `app`, bound to `a`.
void declare_options(CLI::App& app, CliArgs& a, const std::string& readers);

/// The job every input runs, from checked options (ranges, combinations, names the registry
/// knows, the position); an error is a usage error.
Expected<JobOptions> job_options(const CliArgs& a, const CLI::App& app, const Registry& registry);

/// imucal-batch --field LAT,LON[,ALT_M[,DATE]]: prints (and with --json writes) the expected
/// field; returns the exit status.
int print_field(const CliArgs& a);

/// The JSON file each input writes ("" for none), checked for collisions; --out is created.
Expected<std::vector<std::string>> json_paths(const CliArgs& a);

}  // namespace imucal::batch
