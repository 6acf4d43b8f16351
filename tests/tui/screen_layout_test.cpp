// The screen's rows at 80x24 (the smallest supported) and larger: nothing wider than the
// terminal, the magnetometer hint whole (wrapped, not cut), every coverage band (the caps too)
// and every parameter shown in the phase they belong to, the key line last.
#include <gtest/gtest.h>

#include "screen_layout.hpp"

namespace imucal::tui {
namespace {

SessionSnapshot mag_phase_snapshot() {
  SessionSnapshot s;
  s.phase = SessionPhase::kMag;
  s.link_up = true;
  s.firmware = "px4";
  s.status = "phase: magnetometer";
  s.instruction = "tumble slowly through every direction (gaps 30 %, goal 15 %)";
  s.mag_progress = "gaps 30 % (goal at most 15 %)";
  s.advice = "fill the empty part of the sphere: point the nose (magnetic) south-west and 50 deg up, right side 6 deg down "
             "(heading 237, pitch +50, roll +6 deg)";
  for (std::size_t i = 0; i < s.mag_cells.size(); ++i) s.mag_cells[i] = static_cast<int>(i % 4);
  for (LiveFit* f : {&s.accel_fit, &s.mag_fit}) {
    f->valid = true;
    f->unit = f == &s.accel_fit ? "m/s^2" : "gauss";
    f->target = "0.4841 gauss (wmm2025)";
  }
  s.accel_fit.names = {"sx", "sy", "sz", "bx", "by", "bz"};
  s.mag_fit.names = {"exx", "eyy", "ezz", "exy", "exz", "eyz", "bx", "by", "bz"};
  for (LiveFit* f : {&s.accel_fit, &s.mag_fit})
    for (const std::string& n : f->names) {
      f->values.push_back(-0.0123456);
      f->sigma.push_back(0.000123);
      f->units.push_back(n[0] == 'b' ? (f == &s.mag_fit ? "gauss" : "m/s^2") : "");
    }
  for (int i = 0; i < 5; ++i) s.events.push_back("event " + std::to_string(i));
  for (const char* n : {"up", "down", "left", "right", "forward", "backward", "45_left", "45_right", "45_forward", "45_backward"}) {
    PoseCheck p;
    p.name = n;
    p.done = p.name.size() < 5;
    s.poses.push_back(p);
  }
  return s;
}

std::string all_text(const std::vector<Row>& rows) {
  std::string t;
  for (const Row& r : rows) t += r.text() + "\n";
  return t;
}

// A CSV replay has no firmware and no MAVLink: said as "firmware none", not "firmware ?" and "MAVLink0".
TEST(ScreenLayout, ReplayWithoutMavlinkShowsNoVersionZero) {
  SessionSnapshot s = mag_phase_snapshot();
  s.firmware.clear();
  s.have_accel = true;
  const std::string head = layout(s, "rec.csv", "", 80, 24).front().text();
  EXPECT_NE(head.find("firmware none"), std::string::npos) << head;
  EXPECT_EQ(head.find("MAVLink"), std::string::npos) << head;
  s.frames = 10, s.mavlink_version = 2, s.firmware = "px4";
  EXPECT_NE(layout(s, "/dev/ttyACM0", "", 80, 24).front().text().find("px4 MAVLink2"), std::string::npos);
}

TEST(ScreenLayout, MagnetometerPhaseFitsEightyColumns) {
  const SessionSnapshot s = mag_phase_snapshot();
  for (const auto& [w, h] : {std::pair{80, 24}, std::pair{100, 30}, std::pair{160, 50}}) {
    const std::vector<Row> rows = layout(s, "/dev/ttyACM0", "", w, h);
    ASSERT_EQ(rows.size(), static_cast<std::size_t>(h));
    for (const Row& r : rows) EXPECT_LT(static_cast<int>(r.text().size()), w) << r.text();
    const std::string t = all_text(rows);
    EXPECT_NE(t.find("S cap"), std::string::npos) << t;
    EXPECT_NE(t.find("N cap"), std::string::npos) << t;
    // Every magnetometer parameter, and the whole hint (its last words too).
    for (const std::string& n : s.mag_fit.names) EXPECT_NE(t.find(" " + n + "="), std::string::npos) << n << "\n" << t;
    std::string flat;  // the rows joined, wrapping undone
    for (const Row& r : rows) {
      std::string x = r.text();
      x.erase(0, x.find_first_not_of(' '));
      flat += x + " ";
    }
    EXPECT_NE(flat.find(s.advice), std::string::npos) << t;
    EXPECT_NE(rows.back().text().find("q quit"), std::string::npos);
  }
}

TEST(ScreenLayout, AccelerometerPhaseShowsPosesAndItsParameters) {
  SessionSnapshot s = mag_phase_snapshot();
  s.phase = SessionPhase::kAccel;
  s.accel_progress = "diag_k needs at least 7 points in at least 6 distinct orientations, got 4 points in 4";
  s.advice = s.accel_progress;
  const std::vector<Row> rows = layout(s, "udp:14550", "", 80, 24);
  const std::string t = all_text(rows);
  for (const std::string& n : s.accel_fit.names) EXPECT_NE(t.find(" " + n + "="), std::string::npos) << n << "\n" << t;
  EXPECT_NE(t.find("45_backward"), std::string::npos) << t;
  EXPECT_EQ(t.find(" next: diag_k needs"), std::string::npos) << t;  // said once, not twice
}

TEST(ScreenLayout, WrapBreaksAtSpacesAndMarksWhatIsLeft) {
  const auto w = wrap("aaa bbb ccc ddd eee", 8, "  ", 2);
  ASSERT_EQ(w.size(), 2u);
  EXPECT_EQ(w[0], "aaa bbb");
  EXPECT_NE(w[1].find("..."), std::string::npos);
  EXPECT_EQ(wrap("short", 80, "", 3), std::vector<std::string>{"short"});
}

// Status and event lines wrap as the others do (they were cut at 80 columns), and the advisor's
// "next pose: ..." is not labelled "next:" again.
TEST(ScreenLayout, StatusAndEventsWrapAndNextIsSaidOnce) {
  SessionSnapshot s = mag_phase_snapshot();
  s.phase = SessionPhase::kAccel;
  s.status = "hold refused: same orientation as point 3 (tilted 45 deg from nose down toward right side down); turn to a new pose";
  s.events = {s.status, "GPS fix 47.39770, 8.54560: WMM F 48512 nT, I 63.4 deg, g 9.80742 m/s^2; the field and gravity targets follow it"};
  s.advice = "next pose: left side down (worst-case tilt error 0.12 -> 0.06 deg)";
  const std::vector<Row> rows = layout(s, "/dev/ttyACM0", "", 80, 40);
  std::string flat;
  for (const Row& r : rows) {
    EXPECT_LT(static_cast<int>(r.text().size()), 80) << r.text();
    std::string x = r.text();
    x.erase(0, x.find_first_not_of(' '));
    flat += x + " ";
  }
  EXPECT_NE(flat.find("status: " + s.status), std::string::npos) << flat;
  EXPECT_NE(flat.find("- " + s.events[1]), std::string::npos) << flat;
  EXPECT_NE(flat.find("next pose: left side down (worst-case"), std::string::npos) << flat;
  EXPECT_EQ(flat.find("next: next pose"), std::string::npos) << flat;
}

}  // namespace
}  // namespace imucal::tui
