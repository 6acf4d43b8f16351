#pragma once
// Why a session stopped short, in words (no curses, so that tests can check it).

#include <string>

#include "imucal/session.hpp"

namespace imucal::tui {

/// What the session still lacks in its phase: "accelerometer phase not complete: ...". A phase
/// whose goals are met but that had not ended says so (a replay takes every magnetometer sample
/// to the end of the log; live, the phase ends once its goals are met). `replay`: a log, not a vehicle.
std::string missing_reason(const SessionSnapshot& s, bool replay);

/// The note when a replayed log ends before the session finished: what was missing, or (the
/// usual end of a replay) that the magnetometer phase met its goals and every sample is fitted.
std::string log_end_note(const SessionSnapshot& s);

}  // namespace imucal::tui
