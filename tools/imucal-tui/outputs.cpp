#include "outputs.hpp"

#include <filesystem>
#include <fmt/format.h>

namespace imucal::tui {

OutputPaths OutputPaths::from_out(const std::string& out, const std::string& firmware) {
  namespace fs = std::filesystem;
  const fs::path p(out);
  const std::string stem = (p.parent_path() / p.stem()).string();
  OutputPaths o;
  o.json = out;
  o.params = stem + (firmware == "ardupilot" ? ".param" : ".params");
  o.tlog = stem + ".tlog";
  o.backup = stem + ".backup.params";
  return o;
}

Saved save_session(Session& session, const Registry& registry, const OutputPaths& paths) {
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
  put(paths.json, to_json(s.result));
  if (!snap.firmware.empty() && !s.result.calibrations.empty()) {
    auto ex = registry.exporter(snap.firmware == "ardupilot" ? "ardupilot" : "px4");
    if (ex) {
      auto text = (*ex)->render(s.result, ExportOptions{true});
      if (text) put(paths.params, *text);
      else s.errors.push_back("parameter file: " + text.error().message);
    }
  }
  const auto& rec = session.recording();
  if (!rec.empty()) put(paths.tlog, std::string_view(reinterpret_cast<const char*>(rec.data()), rec.size()));
  for (const SensorResult& r : s.result.calibrations) {
    s.summary += r.brief();
    if (r.quality) s.summary += "    verdict: " + r.quality->verdict + "\n";
  }
  for (const SensorFailure& f : s.result.failures)
    s.summary += fmt::format("  {}{}: FAILED: {}\n", to_string(f.sensor.kind), f.sensor.instance, f.error.message);
  return s;
}

}  // namespace imucal::tui
