#include "vehicle_write.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <iostream>
#include <regex>
#include <sstream>

namespace imucal::tui {
namespace {

constexpr double kRollbackTimeout_s = 60;

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

// Steps the link until the write is done or failed; a timeout or `stop` cancels it.
WriteProgress wait_write(Session& session, Source& src, double timeout_s, const volatile std::sig_atomic_t* stop) {
  const std::int64_t t0 = wall_us();
  for (;;) {
    src.step(session, 20);
    const WriteProgress p = session.snapshot().write;
    if (p.state == WriteProgress::State::kDone || p.state == WriteProgress::State::kFailed) return p;
    if (stop != nullptr && *stop) session.cancel_write("interrupted");
    else if (static_cast<double>(wall_us() - t0) * 1e-6 > timeout_s) session.cancel_write(fmt::format("timed out after {:.0f} s", timeout_s));
  }
}

void report_failure(const WriteProgress& p, std::size_t total) {
  std::cerr << "imucal-tui: write failed: " << p.message << "\n";
  for (const auto& m : p.mismatches) std::cerr << "  " << m << "\n";
  std::cerr << fmt::format("imucal-tui: the vehicle took {} of {} values before it stopped{}{}\n", p.confirmed.size(), total,
                           p.confirmed.empty() ? "" : ": ", join(p.confirmed));
}

// Writes the backup's values back; reports whether they read back equal.
void roll_back(Session& session, Source& src, const std::string& backup_text, const std::string& backup_path) {
  auto old = parse_param_text(backup_text, backup_path);
  const std::string restore_hint = fmt::format("; the previous values are in {} (imucal-tui PORT --restore {})", backup_path, backup_path);
  if (!old) {
    std::cerr << "imucal-tui: ROLLBACK NOT POSSIBLE: " << old.error().message << restore_hint << "\n";
    return;
  }
  std::cerr << fmt::format("imucal-tui: rolling back: writing the {} previous values from {}\n", old->size(), backup_path);
  if (auto w = session.write_parameters(*old); !w) {
    std::cerr << "imucal-tui: ROLLBACK NOT STARTED: " << w.error().message << restore_hint << "\n";
    return;
  }
  const WriteProgress p = wait_write(session, src, kRollbackTimeout_s, nullptr);  // not stopped by a second Ctrl-C
  if (p.state == WriteProgress::State::kDone) {
    std::cerr << "imucal-tui: rollback: " << p.message << ": the vehicle has its previous values again\n";
    return;
  }
  std::cerr << "imucal-tui: ROLLBACK FAILED: " << p.message << "\n";
  for (const auto& m : p.mismatches) std::cerr << "  " << m << "\n";
  std::cerr << fmt::format("imucal-tui: the vehicle may hold a mix of old and new values (rollback took {} of {}){}\n",
                           p.confirmed.size(), old->size(), restore_hint);
}

}  // namespace

int write_with_rollback(Session& session, Source& src, const ParamSet& params, const std::string& backup_path,
                        double timeout_s, const volatile std::sig_atomic_t& stop) {
  std::vector<std::string> names;
  for (const auto& [k, v] : params) names.push_back(k);
  auto backup = session.backup_text(names);
  if (!backup) {
    std::cerr << "imucal-tui: not writing: " << backup.error().message << "\n";
    return 1;
  }
  if (auto w = write_file_atomic(backup_path, *backup); !w) {
    std::cerr << "imucal-tui: not writing: the backup could not be saved: " << w.error().message << "\n";
    return 1;
  }
  std::cerr << "imucal-tui: backup of the current values: " << backup_path << "\n";
  if (auto w = session.write_parameters(params); !w) {
    std::cerr << "imucal-tui: not writing: " << w.error().message << "\n";
    return 1;
  }
  const WriteProgress p = wait_write(session, src, timeout_s, &stop);
  if (p.state == WriteProgress::State::kDone) {
    std::cerr << "imucal-tui: " << p.message << "\n";
    return 0;
  }
  report_failure(p, params.size());
  roll_back(session, src, *backup, backup_path);
  return 1;
}

void Rollback::arm(std::string backup_text, std::string backup_path) {
  text_ = std::move(backup_text);
  path_ = std::move(backup_path);
  rolling_ = false;
}

std::string Rollback::poll(Session& session) {
  using St = WriteProgress::State;
  const WriteProgress p = session.snapshot().write;
  if (text_.empty() || (p.state != St::kDone && p.state != St::kFailed)) return {};
  if (rolling_ || p.state == St::kDone) {
    text_.clear();
    if (!rolling_) return {};
    return p.state == St::kDone ? "write failed; rolled back: " + p.message
                                : "ROLLBACK FAILED: " + p.message + "; the old values are in " + path_;
  }
  const std::string took = fmt::format("write failed after {} of {} ({})", p.confirmed.size(), p.total, p.message);
  auto old = parse_param_text(text_, path_);
  if (!old) return text_.clear(), took + "; cannot roll back: " + old.error().message;
  if (auto w = session.write_parameters(*old); !w) return text_.clear(), took + "; cannot roll back: " + w.error().message;
  rolling_ = true;
  return took + "; rolling back to " + path_;
}

std::vector<int> param_file_vehicles(std::string_view text) {
  std::vector<int> ids;
  std::istringstream in{std::string(text)};
  std::string line;
  static const std::regex qgc(R"(^\s*(\d+)\s+\d+\s+[A-Za-z][A-Za-z0-9_]*\s+\S+(\s+\d+)?\s*$)");
  std::smatch m;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (!std::regex_match(line, m, qgc)) continue;
    const int id = std::stoi(m[1].str());
    if (std::find(ids.begin(), ids.end(), id) == ids.end()) ids.push_back(id);
  }
  return ids;
}

bool is_calibration_param(const std::string& name) {
  static const std::regex cal(
      R"(CAL_(ACC|MAG|GYRO)\d_([XYZ](OFF|SCALE|ODIAG|COMP)|ID))"                          // PX4
      R"(|INS_(ACC|GYR)\d?(OFFS|SCAL)_[XYZ]|INS_ACC\d?_ID)"                              // ArduPilot IMU
      R"(|COMPASS_(OFS|DIA|ODI)\d?_[XYZ]|COMPASS_SCALE\d?|COMPASS_DEV_ID\d?)");          // ArduPilot compass
  return std::regex_match(name, cal);
}

namespace {

// The file's vehicle must be the connected one; a file of several vehicles is refused.
bool same_vehicle(const std::string& file, std::string_view text, int vehicle) {
  const std::vector<int> ids = param_file_vehicles(text);
  if (ids.empty()) {
    std::cerr << "imucal-tui: warning: " << file << " names no vehicle id (not a QGroundControl .params file): it cannot be "
              << "checked against vehicle " << vehicle << "\n";
    return true;
  }
  if (ids.size() > 1) {
    std::string l;
    for (int id : ids) l += (l.empty() ? "" : " and ") + std::to_string(id);
    std::cerr << "imucal-tui: not restoring: " << file << " holds parameters of vehicles " << l << "; restore one vehicle's file\n";
    return false;
  }
  if (ids[0] != vehicle) {
    std::cerr << fmt::format("imucal-tui: not restoring: {} is a backup of vehicle {}, the connected vehicle is {} "
                             "(--target-sysid {} talks to vehicle {} if it is on this link)\n", file, ids[0], vehicle, ids[0], ids[0]);
    return false;
  }
  return true;
}

}  // namespace

int run_restore(Session& session, Source& src, const RestoreOptions& ro, const volatile std::sig_atomic_t& stop) {
  auto file = read_text_file(ro.file);
  if (!file) {
    std::cerr << "imucal-tui: --restore: " << file.error().message << "\n";
    return 1;
  }
  const std::string& text = *file;
  auto params = parse_param_text(text, ro.file);
  if (!params) {
    std::cerr << "imucal-tui: " << params.error().message << "\n";
    return 1;
  }
  if (!same_vehicle(ro.file, text, session.snapshot().vehicle_sysid)) return 1;
  std::vector<std::string> skipped;
  if (!ro.all_parameters) {
    for (auto it = params->begin(); it != params->end();)
      if (is_calibration_param(it->first)) ++it;
      else skipped.push_back(it->first), it = params->erase(it);
  }
  if (!skipped.empty())
    std::cerr << fmt::format("imucal-tui: --restore: skipping {} parameter{} that {} not calibration (--all-parameters writes them): {}\n",
                             skipped.size(), skipped.size() == 1 ? "" : "s", skipped.size() == 1 ? "is" : "are", join(skipped));
  if (params->empty()) {
    std::cerr << "imucal-tui: not restoring: " << ro.file << " holds no calibration parameters\n";
    return 1;
  }
  return write_with_rollback(session, src, *params, ro.backup_path, ro.timeout_s, stop);
}

}  // namespace imucal::tui
