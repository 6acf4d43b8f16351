// imucal-batch --combine: one JSON, one set of exports, one report page for all the inputs,
// named after the first input (<stem>-combined); nothing is written when the logs do not
// combine (another vehicle, a compass missing).

#include "batch_combine.hpp"

#include <unistd.h>

#include <filesystem>
#include <fmt/format.h>
#include <iostream>

namespace fs = std::filesystem;

namespace imucal::batch {

namespace {

struct Outputs {
  std::string json;  // "" none
  std::vector<NamedPath> all;
};

Expected<Outputs> plan_outputs(const Registry& registry, const CliArgs& a, const JobOptions& jo) {
  Outputs o;
  const std::string stem = combined_stem(a.inputs);
  if (a.out_dir == "-") return make_error(ErrorCode::kInvalidArgument, "--out takes a folder; --json - writes the combined JSON to standard output");
  if (!a.json_file.empty()) o.json = a.json_file;
  else if (!a.out_dir.empty()) o.json = (fs::path(a.out_dir) / (stem + ".json")).string();
  if (!o.json.empty()) o.all.push_back({a.out_dir.empty() ? "--json" : "--out", o.json});
  if (!a.report.empty()) o.all.push_back({"--report", a.report});
  for (const auto& e : jo.exports)
    if (auto ex = registry.exporter(e)) o.all.push_back({"--export " + e, (fs::path(jo.export_dir.empty() ? "." : jo.export_dir) / (stem + (*ex)->file_extension())).string()});
  return o;
}

}  // namespace

int run_combine(const Registry& registry, const CliArgs& a, const JobOptions& jo) {
  auto outs = plan_outputs(registry, a, jo);
  if (!outs) return usage_error(outs.error().message);
  std::vector<NamedPath> inputs;
  for (const auto& in : a.inputs) inputs.push_back({"input", in});
  if (auto d = check_distinct_outputs(inputs, outs->all); !d) return usage_error(d.error().message);
  if (!a.out_dir.empty()) {
    std::error_code ec;
    fs::create_directories(a.out_dir, ec);
    if (ec) return usage_error("--out " + a.out_dir + ": " + ec.message());
  }
  for (const NamedPath& o : outs->all)
    if (auto w = check_writable(o.path); !w) return usage_error(o.role + ": " + w.error().message);
  bool any_stdout = false;
  for (const NamedPath& o : outs->all) any_stdout = any_stdout || o.path == "-";
  std::ostream& text_out = any_stdout ? std::cerr : std::cout;
  auto status = [&](const std::string& stage) {
    if (!a.quiet && ::isatty(STDERR_FILENO) == 0 && stage.rfind("reading ", 0) == 0) std::cerr << "imucal-batch: " << stage << "\n";
  };
  JobResult jr = run_combined_job(registry, a.inputs, jo, status);
  if (!jr.fatal.empty()) {
    text_out << "combined " << a.inputs.size() << " logs: FAILED: " << jr.fatal << "\n";
    if (!a.quiet) std::cerr << fmt::format("imucal-batch: 0 of 1 combined result ({} inputs) calibrated\n", a.inputs.size());
    return 1;
  }
  bool ok = jr.ok();
  if (!outs->json.empty()) {
    bool replaced = false;
    if (auto w = write_file_atomic(outs->json, to_json(jr.result, 2, &replaced)); !w) jr.text += "  FAILED: " + w.error().message + "\n", ok = false;
    if (replaced) jr.text += std::string("  warning: ") + kUtf8ReplacedWarning + " (" + outs->json + ")\n";
  }
  if (!a.report.empty()) {
    if (auto w = write_file_atomic(a.report, html_report(jr.result)); !w) jr.text += "  FAILED: " + w.error().message + "\n", ok = false;
    else if (!a.quiet) std::cerr << "imucal-batch: report written to " << a.report << "\n";
  }
  if (!a.quiet || !ok) text_out << jr.text;
  text_out.flush();
  if (!a.quiet)
    std::cerr << fmt::format("imucal-batch: {} of 1 combined result ({} inputs) calibrated\n", ok ? 1 : 0, a.inputs.size());
  return ok ? 0 : 1;
}

}  // namespace imucal::batch
