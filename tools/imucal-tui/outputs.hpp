#pragma once
// What a finished session leaves on disk (regular files replaced atomically): the result JSON
// (the same document as imucal-batch), the firmware's parameter file, and the tlog recording.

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

/// Every file a session with `--out out` may write (both parameter-file names: the firmware
/// is not known before the vehicle answers), named by what they are.
std::vector<NamedPath> planned_outputs(const std::string& out);

/// Where `--restore FILE` keeps the vehicle's values before restoring: FILE's stem +
/// ".before-restore.params" beside it, numbered (-2, -3, ...) rather than replacing an older one.
std::string restore_backup_path(const std::string& restore);

/// Before the session: refuses an output that is an input or another output, creates the
/// outputs' folders and checks that each can be written.
Expected<void> check_outputs(const std::vector<NamedPath>& inputs, const std::vector<NamedPath>& outputs);

/// Finishes the session and writes the files; `written` lists them, errors say which failed.
struct Saved {
  InputResult result;
  std::vector<std::string> written;
  std::vector<std::string> errors;
  std::string summary;  ///< one line per sensor: parameters, residuals, verdict
};
/// A non-empty `partial_reason` (timeout, interrupt) marks the JSON `"partial": true` with the
/// reason, and no parameter file is written (a partial result is not for a vehicle).
Saved save_session(Session& session, const Registry& registry, const OutputPaths& paths,
                   const std::string& partial_reason = {});

}  // namespace imucal::tui
