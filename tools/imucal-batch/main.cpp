// imucal-batch: calibrates accelerometers and magnetometers from recorded files.
#include <algorithm>
#include <fmt/format.h>
#include <filesystem>
#include <iostream>

#include "batch_cli.hpp"
#include "batch_combine.hpp"
#include "batch_run.hpp"

namespace fs = std::filesystem;
using namespace imucal;
using batch::usage_error;

namespace {

// The NAME.wmm files of a folder, sorted: " wmm2010 wmm2015v2 ...".
std::string models_in(const std::string& dir) {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.path().extension() == ".wmm") names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  std::string t;
  for (const auto& n : names) t += " " + n;
  return names.empty() ? " none" : t;
}

struct FilePlan {
  std::vector<NamedPath> inputs, outputs;
};

// Every file the run reads and every one it writes, the derived ones too (exports, report pages).
FilePlan plan_files(const Registry& registry, const std::vector<std::string>& inputs, const std::vector<std::string>& out_paths,
                    const std::string& out_role, const std::string& decal_file, const std::string& report,
                    const batch::JobOptions& jo) {
  FilePlan f;
  for (const auto& in : inputs) f.inputs.push_back({"input", in});
  if (!jo.gyro_file.empty()) f.inputs.push_back({"--gyro-file", jo.gyro_file});
  if (!decal_file.empty()) f.inputs.push_back({"--decal-params", decal_file});
  for (const auto& o : out_paths)
    if (!o.empty()) f.outputs.push_back({out_role, o});
  if (!report.empty()) f.outputs.push_back({"--report", report});
  if (!jo.export_samples.empty()) f.outputs.push_back({"--export-samples", jo.export_samples});
  for (const auto& in : inputs) {
    const std::string stem = fs::path(in).stem().string();
    if (!report.empty() && inputs.size() > 1)
      f.outputs.push_back({"--report page", (fs::path(report).parent_path() / (stem + ".html")).string()});
    if (jo.list_only || !jo.export_samples.empty()) continue;
    for (const auto& e : jo.exports)
      if (auto ex = registry.exporter(e))
        f.outputs.push_back({"--export " + e, (fs::path(jo.export_dir.empty() ? "." : jo.export_dir) / (stem + (*ex)->file_extension())).string()});
  }
  return f;
}

// Before any work: no output overwrites an input or another output, and each can be written.
int check_files(const FilePlan& plan, const std::string& report, std::size_t inputs) {
  if (!report.empty() && inputs > 1)  // the pages go beside the index: never beside /dev/null
    if (auto d = check_derivable({"--report", report}, "with several inputs the report writes one page each beside it"); !d)
      return usage_error(d.error().message);
  if (auto d = check_distinct_outputs(plan.inputs, plan.outputs); !d) return usage_error(d.error().message);
  for (const NamedPath& o : plan.outputs)
    if (auto w = check_writable(o.path); !w) return usage_error(o.role + ": " + w.error().message);
  return 0;
}

// What the run did, counted truthfully: inputs done in full, and (calibrating) the sensors of
// all inputs calibrated and failed, and the exports refused ("0 of 1 input in full: 2 of 3
// sensors calibrated" when one compass failed).
std::string summary_line(const batch::CliArgs& a, const std::vector<batch::JobResult>& results) {
  std::size_t full = 0, sensors = 0, failed = 0, thermal = 0, exports = 0;
  for (const auto& r : results) {
    full += r.ok() ? 1 : 0;
    sensors += r.result.calibrations.size();
    thermal += r.result.thermal.size();
    exports += r.export_errors.size();
    for (const SensorFailure& f : r.result.failures) failed += f.error.message.rfind("nothing to calibrate", 0) == 0 ? 0 : 1;
  }
  const std::string inputs = fmt::format("{} of {} input{}", full, a.inputs.size(), a.inputs.size() == 1 ? "" : "s");
  if (a.list) return "imucal-batch: " + inputs + " listed";
  if (!a.export_samples.empty()) return "imucal-batch: " + inputs + " exported";
  std::string t = "imucal-batch: " + inputs + " calibrated in full";
  if (sensors + failed > 0) t += fmt::format(": {} of {} sensor{} calibrated", sensors, sensors + failed, sensors + failed == 1 ? "" : "s");
  if (thermal > 0) t += fmt::format("{} {} thermal fit{}", sensors + failed > 0 ? "," : ":", thermal, thermal == 1 ? "" : "s");
  if (exports > 0) t += fmt::format("; {} export{} refused", exports, exports == 1 ? "" : "s");
  return t;
}

// The built-in readers, as --help and --format name them.
std::string reader_list() {
  std::string out;
  for (const std::string& n : Registry::with_builtins().reader_names()) out += (out.empty() ? "" : ", ") + n;
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"imucal-batch: calibrate accelerometers and magnetometers from recorded files\n"
               "(PX4 ULog, ArduPilot DataFlash, MAVLink tlog, CSV, MATLAB PSP binary logger, MATLAB .mat, imu_tk text;\n"
               "format detected from content)"};
  batch::CliArgs a;
  batch::declare_options(app, a, reader_list());
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }
  if (a.show_version) {
    std::cout << "imucal-batch " << version() << "\n";
    for (const std::string& d : magnetic_model_dirs()) std::cout << "magnetic models: " << d << ":" << models_in(d) << "\n";
    return 0;
  }
  if (!a.field_query.empty()) return batch::print_field(a);
  Registry loading = Registry::with_builtins();
  if (auto r = loading.load_plugins_from_env(); !r) return usage_error(r.error().message);
  for (const auto& p : a.plugins)
    if (auto r = loading.load_plugin(p); !r) return usage_error(r.error().message);
  const Registry registry = std::move(loading);
  auto jo = batch::job_options(a, app, registry);
  if (!jo) return usage_error(jo.error().message);
  if (a.combine) return batch::run_combine(registry, a, *jo);
  auto json_paths = batch::json_paths(a);
  if (!json_paths) return usage_error(json_paths.error().message);
  if (a.report == "-" && a.inputs.size() != 1) return usage_error("--report - takes a single input (several write one page each)");
  const FilePlan plan = plan_files(registry, a.inputs, *json_paths, a.out_dir.empty() ? "--json" : "--out", a.decal_file, a.report, *jo);
  if (int rc = check_files(plan, a.report, a.inputs.size()); rc != 0) return rc;
  // With an output on stdout the tables go to stderr, so that stdout holds the file alone.
  bool any_stdout = false;
  for (const NamedPath& o : plan.outputs) any_stdout = any_stdout || o.path == "-";
  const std::vector<batch::JobResult> results = batch::run_inputs(registry, a, *jo, *json_paths, any_stdout ? std::cerr : std::cout);
  bool ok = a.report.empty() || batch::write_report(a, results);
  std::size_t calibrated = 0;
  for (const auto& r : results) calibrated += r.ok() ? 1 : 0;
  ok = ok && calibrated == results.size();
  if (!a.quiet) std::cerr << summary_line(a, results) << "\n";
  return ok ? 0 : 1;
}
