// Why --auto stopped short: a magnetometer phase whose goals are met but which had not ended is
// not reported as "goals met" (that read as the reason for a partial result).
#include <gtest/gtest.h>

#include "progress_text.hpp"

namespace imucal::tui {
namespace {

SessionSnapshot mag_goals_met() {
  SessionSnapshot s;
  s.phase = SessionPhase::kMag;
  s.mag_samples = 6983;
  s.mag_complete = true;
  return s;
}

TEST(ProgressText, ReplayTimedOutWithTheGoalsMetSaysTheLogHadNotEnded) {
  const std::string r = missing_reason(mag_goals_met(), true);
  EXPECT_EQ(r.find("magnetometer goals met with"), std::string::npos) << r;
  EXPECT_NE(r.find("the log had not ended"), std::string::npos) << r;
  EXPECT_NE(r.find("6983 samples"), std::string::npos) << r;
}

TEST(ProgressText, LiveWithTheGoalsMetSaysThePhaseHadNotEnded) {
  const std::string r = missing_reason(mag_goals_met(), false);
  EXPECT_NE(r.find("the magnetometer phase had not ended"), std::string::npos) << r;
}

TEST(ProgressText, WhatIsMissingIsNamed) {
  SessionSnapshot s = mag_goals_met();
  s.mag_complete = false;
  s.mag_progress = "gaps 30 % (goal at most 15 %)";
  EXPECT_NE(missing_reason(s, true).find("magnetometer phase not complete: 6983 samples; gaps 30 %"), std::string::npos);
  EXPECT_NE(log_end_note(s).find("the log ended in the magnetometer phase: magnetometer phase not complete"), std::string::npos)
      << log_end_note(s);
}

TEST(ProgressText, ALogThatEndsWithTheGoalsMetIsTheUsualEnd) {
  const std::string n = log_end_note(mag_goals_met());
  EXPECT_EQ(n, "the log ended in the magnetometer phase with its goals met (6983 samples); fitting every sample");
}

}  // namespace
}  // namespace imucal::tui
