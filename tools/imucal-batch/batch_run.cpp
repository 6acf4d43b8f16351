// imucal-batch's run over its inputs: jobs in parallel, tables in input order, the JSON of
// each input and the HTML report.

#include "batch_run.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <fmt/format.h>
#include <iostream>
#include <mutex>
#include <numeric>
#include <thread>

namespace fs = std::filesystem;

namespace imucal::batch {

std::vector<JobResult> run_inputs(const Registry& registry, const CliArgs& a, const JobOptions& jo,
                                  const std::vector<std::string>& json_paths, std::ostream& text_out) {
  const bool tty = ::isatty(STDERR_FILENO) != 0;
  std::vector<JobResult> results(a.inputs.size());
  std::vector<char> done(a.inputs.size(), 0);
  // Largest first: a big file started last would run alone at the end while the other jobs idle.
  // Tables and results stay in input order.
  std::vector<std::size_t> order(a.inputs.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  if (a.jobs > 1) {
    std::vector<std::uintmax_t> bytes(a.inputs.size(), 0);
    for (std::size_t i = 0; i < a.inputs.size(); ++i) {
      std::error_code ec;
      const auto n = fs::file_size(a.inputs[i], ec);
      bytes[i] = ec ? 0 : n;  // unreadable: its error comes from the job
    }
    std::stable_sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) { return bytes[x] > bytes[y]; });
  }
  std::atomic<std::size_t> next{0}, finished{0};
  std::mutex out_mu;
  std::size_t printed = 0;
  auto flush_in_order = [&] {
    // Print tables in input order as soon as the earlier ones are done.
    while (printed < a.inputs.size() && done[printed]) {
      const JobResult& jr = results[printed];
      if (tty && !a.quiet) std::cerr << "\r\033[K";
      if (!jr.fatal.empty()) {
        text_out << a.inputs[printed] << ": FAILED: " << jr.fatal << "\n";
      } else if (!a.quiet || !jr.ok()) {
        text_out << jr.text;
      }
      text_out.flush();
      ++printed;
    }
  };
  auto worker = [&] {
    for (;;) {
      const std::size_t k = next++;
      if (k >= a.inputs.size()) return;
      const std::size_t i = order[k];
      auto status = [&](const std::string& stage) {
        if (a.quiet) return;
        std::lock_guard<std::mutex> lk(out_mu);
        if (tty) {
          // A bar over the inputs, and the stage of this one (a long input shows its progress).
          const std::size_t f = finished.load();
          const int width = 30, filled = static_cast<int>(width * f / a.inputs.size());
          std::cerr << fmt::format("\r\033[K[{}{}] {}/{} {}: {}", std::string(filled, '#'),
                                   std::string(width - filled, '.'), f, a.inputs.size(), a.inputs[i], stage);
        } else if (stage.rfind("reading", 0) == 0) {
          std::cerr << fmt::format("imucal-batch: [{}/{}] {}\n", i + 1, a.inputs.size(), a.inputs[i]);
        }
        std::cerr.flush();
      };
      JobResult jr = run_job(registry, a.inputs[i], jo, status);
      if (jr.fatal.empty() && !json_paths[i].empty()) {
        bool replaced = false;
        auto w = write_file_atomic(json_paths[i], jr.listed ? jr.list_json : to_json(jr.result, 2, &replaced));
        if (!w) jr.fatal = w.error().message;
        if (replaced) jr.text += std::string("  warning: ") + kUtf8ReplacedWarning + " (" + json_paths[i] + ")\n";
      }
      std::lock_guard<std::mutex> lk(out_mu);
      results[i] = std::move(jr);
      done[i] = 1;
      ++finished;
      flush_in_order();
    }
  };
  std::vector<std::thread> pool;
  for (int k = 0; k < std::min<int>(a.jobs, static_cast<int>(a.inputs.size())); ++k) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  if (tty && !a.quiet) std::cerr << "\r\033[K";
  return results;
}

bool write_report(const CliArgs& a, const std::vector<JobResult>& results) {
  bool ok = true;

    std::vector<InputResult> rs;
    std::vector<std::string> links;
    const fs::path rp(a.report);
    for (std::size_t i = 0; i < a.inputs.size(); ++i) {
      if (!results[i].fatal.empty()) {
        InputResult fr;
        fr.input = a.inputs[i];
        fr.failures.push_back({SensorId{}, Error{ErrorCode::kIo, results[i].fatal}});
        rs.push_back(fr);
        links.push_back("");
        continue;
      }
      rs.push_back(results[i].result);
      if (a.inputs.size() == 1) continue;
      const fs::path page = rp.parent_path() / (fs::path(a.inputs[i]).stem().string() + ".html");
      if (auto w = write_file_atomic(page.string(), html_report(results[i].result)); !w) {
        std::cerr << "imucal-batch: " << w.error().message << "\n";
        ok = false;
      }
      links.push_back(page.filename().string());
    }
    const std::string text = a.inputs.size() == 1 ? html_report(rs[0]) : html_summary(rs, links);
    if (auto w = write_file_atomic(a.report, text); !w) {
      std::cerr << "imucal-batch: " << w.error().message << "\n";
      ok = false;
    } else if (!a.quiet) {
      std::cerr << "imucal-batch: report written to " << a.report << "\n";
    }
  return ok;
}

}  // namespace imucal::batch
