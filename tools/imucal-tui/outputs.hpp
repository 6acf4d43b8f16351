#pragma once
// What a finished session leaves on disk (all written atomically): the result JSON (the same
// document as imucal-batch), the firmware's parameter file, and the tlog recording.

#include <string>
#include <vector>

#include "imucal/imucal.hpp"
#include "imucal/session.hpp"

namespace imucal::tui {

struct OutputPaths {
  std::string json;     ///< --out
  std::string params;   ///< <out stem>.params (PX4) / .param (ArduPilot)
  std::string tlog;     ///< <out stem>.tlog
  std::string backup;   ///< <out stem>.backup.params (before a write)
  static OutputPaths from_out(const std::string& out, const std::string& firmware);
};

/// Finishes the session and writes the files; `written` lists them, errors say which failed.
struct Saved {
  InputResult result;
  std::vector<std::string> written;
  std::vector<std::string> errors;
  std::string summary;  ///< one line per sensor: parameters, residuals, verdict
};
Saved save_session(Session& session, const Registry& registry, const OutputPaths& paths);

}  // namespace imucal::tui
