// One input of imucal-batch: the library's pipeline (calibrate_input) or, for --list and
// --export-samples, its read stage; then the parameter files and the text.

#include "batch_job.hpp"

#include <filesystem>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "batch_list.hpp"
#include "batch_text.hpp"
#include "sample_export.hpp"

namespace imucal::batch {

namespace {

PipelineOptions pipeline_options(const JobOptions& o, const std::function<void(const std::string&)>& status) {
  PipelineOptions p;
  p.sensors = o.sensors;
  p.accel = o.accel;
  p.mag = o.mag;
  p.reader = o.reader;
  p.format = o.format;
  p.gyro_file = o.gyro_file;
  p.decal_params = o.decal_params;
  p.decal_instance = o.decal_instance;
  p.position = o.position;
  p.position_year = o.position_year;
  p.field_model = o.field_model;
  p.gravity_given = o.gravity_given;
  p.field_given = o.field_given;
  p.diagnostics = o.verbose;
  p.plots = o.plots;
  p.thermal = o.thermal;
  p.mag_method = o.mag_method;
  // --list alone keeps running statistics only: memory stays flat whatever the log's size.
  p.keep_samples = !(o.list_only && o.export_samples.empty());
  p.status = status;
  return p;
}

// The samples themselves, with the firmware's calibration undone: no calibration runs.
void write_samples(const Recording& rec, const std::string& path, const JobOptions& options, JobResult* jr) {
  SampleExportOptions eo;
  eo.path = options.export_samples;
  eo.logged = options.export_logged;
  eo.decal_params = options.decal_params ? &options.decal_params->params : nullptr;
  eo.decal_instance = options.decal_instance;
  eo.firmware = rec.firmware_kind().value_or(Firmware::kArduPilot);
  eo.inputs = {path};
  SampleExportResult ex = export_samples(rec.streams, rec.info, rec.params, eo);
  for (const std::string& w : ex.written) jr->text += "  wrote " + w + "\n";
  for (const std::string& n : ex.notes) jr->text += "  " + n + "\n";
  for (const std::string& e : ex.errors) jr->text += "  EXPORT FAILED: " + e + "\n";
  jr->export_errors = ex.errors;
  for (const std::string& w : ex.written) jr->exported.push_back(w.substr(0, w.find(": ")));
}

// --list and --export-samples: the read and position stages only.
JobResult list_job(const Registry& registry, const std::string& path, const JobOptions& options, PipelineOptions po) {
  JobResult jr;
  PipelineRun run;
  run.registry = &registry;
  run.options = std::move(po);
  auto read = stages::read(run, path);
  if (read) read = stages::position_and_date(run);
  if (!read) {
    jr.fatal = read.error().message;
    jr.result.input = path;
    return jr;
  }
  jr.result = run.result;
  list_streams(run.recording, jr.result, options, &jr);
  jr.listed = true;
  if (!options.export_samples.empty()) write_samples(run.recording, path, options, &jr);
  return jr;
}

// Firmware parameter files named by `stem` (the input's, or a combined result's), in --export-dir.
void write_exports(const Registry& registry, const std::string& stem, const JobOptions& options, JobResult* jr) {
  for (const std::string& e : options.exports) {
    auto ex = registry.exporter(e);
    if (!ex) {
      jr->export_errors.push_back(ex.error().message);
      continue;
    }
    auto text = (*ex)->render(jr->result, options.export_options);
    if (!text) {
      jr->export_errors.push_back("--export " + e + ": " + text.error().message);
      continue;
    }
    const std::string out = (std::filesystem::path(options.export_dir.empty() ? "." : options.export_dir) /
                             (stem + (*ex)->file_extension())).string();
    if (auto w = write_file_atomic(out, *text); !w) jr->export_errors.push_back(w.error().message);
    else jr->exported.push_back(out);
  }
}

}  // namespace

JobResult run_job(const Registry& registry, const std::string& path, const JobOptions& options,
                  const std::function<void(const std::string&)>& status) {
  PipelineOptions po = pipeline_options(options, status);
  if (options.list_only || !options.export_samples.empty()) return list_job(registry, path, options, std::move(po));
  JobResult jr;
  auto result = calibrate_input(registry, path, po);
  if (!result) {
    jr.fatal = result.error().message;
    jr.result.input = path;
    return jr;
  }
  jr.result = std::move(*result);
  write_exports(registry, std::filesystem::path(path).stem().string(), options, &jr);
  jr.text += result_text(jr.result, jr, options);
  return jr;
}

std::string combined_stem(const std::vector<std::string>& paths) {
  return (paths.empty() ? std::string("none") : std::filesystem::path(paths[0]).stem().string()) + "-combined";
}

JobResult run_combined_job(const Registry& registry, const std::vector<std::string>& paths, const JobOptions& options,
                           const std::function<void(const std::string&)>& status) {
  JobResult jr;
  auto result = calibrate_combined(registry, paths, pipeline_options(options, status));
  if (!result) {
    jr.fatal = result.error().message;
    jr.result.input = paths.empty() ? std::string() : paths[0];
    jr.result.combined_inputs = paths;
    return jr;
  }
  jr.result = std::move(*result);
  write_exports(registry, combined_stem(paths), options, &jr);
  jr.text += fmt::format("combined {} logs of one vehicle: {}\n", paths.size(), fmt::join(paths, ", "));
  jr.text += result_text(jr.result, jr, options);
  return jr;
}

}  // namespace imucal::batch
