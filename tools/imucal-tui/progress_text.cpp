#include "progress_text.hpp"

#include <fmt/format.h>

namespace imucal::tui {

std::string missing_reason(const SessionSnapshot& s, bool replay) {
  switch (s.phase) {
    case SessionPhase::kConnecting: return "no heartbeat from a vehicle (wrong port or baud, or the board is still booting)";
    case SessionPhase::kParameters: return fmt::format("the parameter list did not complete ({} of {})", s.params_received, s.params_total);
    case SessionPhase::kAccel: {
      if (s.accel_complete)
        return fmt::format("the accelerometer phase had not ended: its goals are met with {} points, the magnetometer phase had not begun",
                           s.accel_points);
      std::string miss;
      for (const PoseCheck& p : s.poses)
        if (!p.done) miss += (miss.empty() ? "" : ", ") + p.name;
      return fmt::format("accelerometer phase not complete: {} points; {}{}", s.accel_points, s.accel_progress,
                         miss.empty() ? "" : " (course poses not held: " + miss + ")");
    }
    case SessionPhase::kMag:
      // "goals met" alone read as success although the session had not finished.
      if (s.mag_complete)
        return replay ? fmt::format("the log had not ended: the magnetometer goals are met with {} samples, but a replay "
                                    "takes every sample to the end of the log",
                                    s.mag_samples)
                      : fmt::format("the magnetometer phase had not ended: its goals are met with {} samples", s.mag_samples);
      return fmt::format("magnetometer phase not complete: {} samples; {}", s.mag_samples, s.mag_progress);
    case SessionPhase::kFinished: return "finished";
  }
  return "?";
}

std::string log_end_note(const SessionSnapshot& s) {
  if (s.phase == SessionPhase::kMag && s.mag_complete)
    return fmt::format("the log ended in the magnetometer phase with its goals met ({} samples); fitting every sample", s.mag_samples);
  return fmt::format("the log ended in the {} phase: {}; fitting what there is", to_string(s.phase), missing_reason(s, true));
}

}  // namespace imucal::tui
