#include "outputs.hpp"

#include <filesystem>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace imucal::tui {

OutputPaths OutputPaths::from_out(const std::string& out, const std::string& firmware) {
  namespace fs = std::filesystem;
  const fs::path p(out);
  const std::string stem = (p.parent_path() / p.stem()).string();
  OutputPaths o;
  o.json = out;
  o.params = stem + (firmware_from_string(firmware) == Firmware::kArduPilot ? ".param" : ".params");
  o.tlog = stem + ".tlog";
  o.backup = stem + ".backup.params";
  return o;
}

std::vector<NamedPath> planned_outputs(const std::string& out) {
  const OutputPaths px4 = OutputPaths::from_out(out, "px4"), ap = OutputPaths::from_out(out, "ardupilot");
  return {{"--out", px4.json},
          {"the recording (--out's stem + .tlog)", px4.tlog},
          {"the PX4 parameter file (--out's stem + .params)", px4.params},
          {"the ArduPilot parameter file (--out's stem + .param)", ap.params},
          {"the backup (--out's stem + .backup.params)", px4.backup}};
}

std::string restore_backup_path(const std::string& restore) {
  namespace fs = std::filesystem;
  const fs::path p(restore);
  const std::string stem = (p.parent_path() / p.stem()).string() + ".before-restore";
  std::string path = stem + ".params";
  std::error_code ec;
  for (int n = 2; fs::exists(fs::symlink_status(path, ec)) && n < 10000; ++n) path = stem + "-" + std::to_string(n) + ".params";
  return path;
}

Expected<void> check_outputs(const std::vector<NamedPath>& inputs, const std::vector<NamedPath>& outputs) {
  if (auto d = check_distinct_outputs(inputs, outputs); !d) return d;
  for (const NamedPath& o : outputs) {
    std::error_code ec;
    const auto dir = std::filesystem::path(resolve_symlinks(o.path)).parent_path();
    if (!dir.empty() && !std::filesystem::exists(dir, ec)) std::filesystem::create_directories(dir, ec);
    if (ec) return make_error(ErrorCode::kIo, o.role + ": " + o.path + ": cannot create the folder " + dir.string() + ": " + ec.message());
    if (auto w = check_writable(o.path); !w) return make_error(ErrorCode::kIo, o.role + ": " + w.error().message);
  }
  return {};
}

namespace {

std::string result_json(const InputResult& result, const std::string& partial_reason, bool* utf8_replaced) {
  const std::string text = to_json(result, 2, utf8_replaced);
  if (partial_reason.empty()) return text;
  nlohmann::ordered_json j = nlohmann::ordered_json::parse(text);
  j["partial"] = true;
  j["partial_reason"] = partial_reason;
  return j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

}  // namespace

Saved save_session(Session& session, const Registry& registry, const OutputPaths& paths, const std::string& partial_reason) {
  Saved s;
  s.result = session.finish();
  const SessionSnapshot snap = session.snapshot();
  auto put = [&](const std::string& path, std::string_view content) {
    std::error_code ec;
    const auto dir = std::filesystem::path(path).parent_path();
    if (!dir.empty()) std::filesystem::create_directories(dir, ec);
    if (auto w = write_file_atomic(path, content); !w) s.errors.push_back(w.error().message);
    else s.written.push_back(path);
  };
  // The recording first: it is what a failed or interrupted session can be redone from.
  const auto& rec = session.recording();
  if (!rec.empty()) put(paths.tlog, std::string_view(reinterpret_cast<const char*>(rec.data()), rec.size()));
  bool replaced = false;
  put(paths.json, result_json(s.result, partial_reason, &replaced));
  if (replaced) s.summary += std::string("  warning: ") + kUtf8ReplacedWarning + " (" + paths.json + ")\n";
  if (partial_reason.empty() && snap.firmware_kind() && !s.result.calibrations.empty()) {
    auto ex = registry.exporter(to_string(*snap.firmware_kind()));
    if (ex) {
      auto text = (*ex)->render(s.result, ExportOptions{true});
      if (text) put(paths.params, *text);
      else s.errors.push_back("parameter file: " + text.error().message);
    }
  }
  for (const SensorResult& r : s.result.calibrations) {
    s.summary += r.brief();
    if (r.quality) s.summary += "    verdict: " + r.quality->verdict + "\n";
  }
  for (const SensorFailure& f : s.result.failures)
    s.summary += fmt::format("  {}{}: FAILED: {}\n", to_string(f.sensor.kind), f.sensor.instance, f.error.message);
  return s;
}

}  // namespace imucal::tui
