#pragma once
// Writing parameters to a vehicle so that it is never left half-written: a backup of the
// current values first, then the write with echo and read-back, and when that stops part-way
// an automatic rollback to the backup. --restore adds the checks a foreign file needs.

#include <csignal>
#include <string>

#include "imucal/imucal.hpp"
#include "imucal/session.hpp"
#include "sources.hpp"

namespace imucal::tui {

/// Backs up the current values of `params` to `backup_path`, writes `params`, reads them
/// back; on any failure (no echo, no read-back, different values, timeout, `stop`) writes
/// the backup values back and reports both steps on stderr. 0 when all read back equal.
int write_with_rollback(Session& session, Source& src, const ParamSet& params, const std::string& backup_path,
                        double timeout_s, const volatile std::sig_atomic_t& stop);

/// The screen's rollback: armed with the backup when a write starts; poll() starts the
/// rollback when that write fails and returns the line to show (empty: nothing new).
class Rollback {
 public:
  void arm(std::string backup_text, std::string backup_path);
  std::string poll(Session& session);

 private:
  std::string text_, path_;
  bool rolling_ = false;
};

/// Vehicle ids named by a QGroundControl .params text (`vehicle component NAME VALUE TYPE`).
std::vector<int> param_file_vehicles(std::string_view text);

/// A calibration parameter of PX4 (CAL_ACCn_*, CAL_MAGn_*, CAL_GYROn_*) or ArduPilot
/// (INS_ACC*OFFS/SCAL, INS_GYR*OFFS, COMPASS_OFS/DIA/ODI/SCALE, device ids).
bool is_calibration_param(const std::string& name);

struct RestoreOptions {
  std::string file;         ///< --restore FILE
  std::string backup_path;  ///< the vehicle's values before the restore
  bool all_parameters = false;
  double timeout_s = 60;
};

/// --restore: the file's vehicle id must be the connected vehicle's; only calibration
/// parameters unless all_parameters (the others are named as skipped); then as above.
int run_restore(Session& session, Source& src, const RestoreOptions& ro, const volatile std::sig_atomic_t& stop);

}  // namespace imucal::tui
