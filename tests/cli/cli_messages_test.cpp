// What imucal-batch says: --list counts what it did and shows its warnings, --help names every
// reader, a failure names its sensor once and speaks of poses, not condition numbers, -v lists
// the holds (of a failed accelerometer too), --sensors keeps other sensors' warnings out.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <regex>

#include "imucal/imucal.hpp"
#include "simulate.hpp"
#include "support/test_util.hpp"

namespace imucal {
namespace {

int batch(const std::string& args, std::string* out) { return test::run(std::string(IMUCAL_BATCH_EXE) + " " + args, out); }

// A row whose accelerometer is NaN (the CSV reader drops it with a warning), 1 µs after t.
std::string fmt_nan_row(std::int64_t t_us) {
  char line[80];
  std::snprintf(line, sizeof line, "%.6f,nan,0,0,,,,,,\n", static_cast<double>(t_us + 1) * 1e-6);
  return line;
}

// A recording of the given course poses (and a tumble when `tumble_s` > 0) as imucal CSV.
std::string recording_csv(std::size_t poses, double tumble_s, int nan_rows = 0) {
  sim::RecordingOptions o;
  o.tumble_s = tumble_s;
  std::vector<Vec3> dirs = sim::course_directions();
  dirs.resize(poses);
  const std::vector<Sample> all = sim::simulate_recording(sim::example_truth(), dirs, o);
  const std::size_t n = all.size() / 3;
  std::string s = "t,ax,ay,az,gx,gy,gz,mx,my,mz\n";
  char line[400];
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 &a = all[i].value, &g = all[n + i].value, &m = all[2 * n + i].value;
    std::snprintf(line, sizeof line, "%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", all[i].t_us * 1e-6, a.x(), a.y(),
                  a.z(), g.x(), g.y(), g.z(), m.x(), m.y(), m.z());
    s += line;
    if (static_cast<int>(i) < nan_rows) s += fmt_nan_row(all[i].t_us);
  }
  return s;
}

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

TEST(CliMessages, ListSaysListedAndShowsItsWarnings) {
  const std::string in = test::tmp_path("msg_list.csv");
  test::write_text(in, recording_csv(10, 5, 7));  // 7 rows with ax = nan: 7 warnings
  std::string out;
  EXPECT_EQ(batch("--list " + in + " " + in, &out), 0) << out;
  EXPECT_NE(out.find("2 of 2 inputs listed"), std::string::npos) << out;
  EXPECT_NE(out.find("[csv], firmware none\n"), std::string::npos) << out;  // not "firmware unknown unknown"
  EXPECT_EQ(out.find("calibrated\n"), std::string::npos) << out;
  EXPECT_NE(out.find("7 warnings:"), std::string::npos) << out;
  EXPECT_EQ(count(out, "is not a finite number"), 2u * 5u) << out;  // five each, then "... 2 more"
  EXPECT_NE(out.find("... 2 more (-v shows all"), std::string::npos) << out;
  EXPECT_EQ(batch("-v --list " + in, &out), 0) << out;
  EXPECT_EQ(count(out, "is not a finite number"), 7u) << out;
}

// Rows recorded twice: the summary per stream is shown before the per-reading lines (five of
// which once hid it unless -v).
TEST(CliMessages, ListShowsTheSummaryOfDroppedReadingsFirst) {
  const std::string in = test::tmp_path("msg_repeat.csv");
  std::string csv = recording_csv(10, 5);
  const std::size_t body = csv.find('\n') + 1;
  std::size_t end = body;
  for (int i = 0; i < 20; ++i) end = csv.find('\n', end) + 1;
  csv += csv.substr(body, end - body);  // 20 rows again at the end: time goes backwards
  test::write_text(in, csv);
  std::string out;
  EXPECT_EQ(batch("--list " + in, &out), 0) << out;
  const std::size_t head = out.find("warnings:\n");
  ASSERT_NE(head, std::string::npos) << out;
  const std::string first = out.substr(head + 10, out.find('\n', head + 10) - head - 10);
  EXPECT_NE(first.find("dropped in all"), std::string::npos) << out;
  EXPECT_LT(out.find("dropped in all"), out.find("reading dropped")) << out;
}

TEST(CliMessages, HelpAndFormatNameEveryReader) {
  std::string out;
  ASSERT_EQ(batch("--help", &out), 0);
  const std::string format_line = out.substr(out.find("--format"), out.find('\n', out.find("--format")) - out.find("--format"));
  for (const std::string& r : Registry::with_builtins().reader_names()) EXPECT_NE(format_line.find(r), std::string::npos) << r;
  for (const char* name : {"ULog", "DataFlash", "tlog"}) EXPECT_NE(out.find(name), std::string::npos) << name;
}

TEST(CliMessages, FailuresNameTheSensorOnceWithoutConditionNumbers) {
  const std::string in = test::tmp_path("msg_three_poses.csv");
  test::write_text(in, recording_csv(3, 0));  // three poses: the accelerometer fails
  std::string out;
  EXPECT_EQ(batch(in, &out), 1) << out;
  std::smatch m;
  auto failure = [&](const std::string& name) {
    EXPECT_TRUE(std::regex_search(out, m, std::regex("  " + name + "[^\n]*FAILED[^\n]*"))) << out;
    EXPECT_EQ(count(m.str(), name), 1u) << m.str();
    EXPECT_EQ(m.str().find("condition"), std::string::npos) << m.str();
    EXPECT_FALSE(std::regex_search(m.str(), std::regex(R"(\d{7,})"))) << m.str();
    return m.str();
  };
  failure("accel0");
  if (!test::shared_data_present()) GTEST_SKIP() << "shared data absent";
  // A static bench log: rank-deficient magnetometer, thin raw streams.
  EXPECT_EQ(batch(std::string(IMUCAL_SHARED_DATA) + "/logs/ulog/px4_cubeorange_small.ulg", &out), 1);
  // A log whose attitude never turned: the field took one direction in the body frame.
  EXPECT_NE(failure("mag0").find("cover only part of the sphere (by the log's attitude"), std::string::npos);
  EXPECT_NE(failure("accel1").find("accel1 (sensor_accel): FAILED: 6 samples"), std::string::npos);
}

TEST(CliMessages, VerboseListsTheHoldsOfAFailedAccelerometer) {
  const std::string in = test::tmp_path("msg_three_poses_v.csv");
  test::write_text(in, recording_csv(3, 0));
  std::string out;
  EXPECT_EQ(batch("-v --sensors accel " + in, &out), 1) << out;
  EXPECT_NE(out.find("accel0 (failed): 3 holds"), std::string::npos) << out;
  EXPECT_EQ(count(out, "    hold "), 3u) << out;  // the simulator's three 4 s holds
}

TEST(CliMessages, SensorsAccelKeepsMagnetometerWarningsOut) {
  if (!test::shared_data_present()) GTEST_SKIP() << "shared data absent";
  for (const char* log : {"/logs/tlog/ardusub_small.tlog", "/logs/dataflash/apm_copter_log171.bin"}) {
    const std::string in = std::string(IMUCAL_SHARED_DATA) + log;
    std::string all, accel;
    batch(in, &all);
    batch("--sensors accel " + in, &accel);
    EXPECT_TRUE(std::regex_search(all, std::regex("mag", std::regex::icase))) << all;  // without --sensors they are there
    EXPECT_FALSE(std::regex_search(accel, std::regex("mag|MAG|magnetometer", std::regex::icase))) << accel;
  }
}

// No position: the heading error uses the inclination the run measured (the simulator's field
// dips atan(0.45 / 0.2) = 66.0 deg), and says so; without the accelerometer there is no dip.
TEST(CliMessages, HeadingErrorUsesTheMeasuredDip) {
  const std::string in = test::tmp_path("msg_dip.csv"), js = test::tmp_path("msg_dip.json"), js_mag = test::tmp_path("msg_dip_mag.json");
  test::write_text(in, recording_csv(10, 60));
  std::string out;
  ASSERT_EQ(batch("--json " + js + " " + in, &out), 0) << out;
  EXPECT_NE(out.find("(measured dip, no position)"), std::string::npos) << out;
  const auto j = nlohmann::json::parse(test::read_text(js));
  nlohmann::json mag;
  for (const auto& c : j["calibrations"])
    if (c["sensor"] == "mag") mag = c;
  const double truth_deg = std::atan2(0.45, 0.2) * 180 / M_PI;
  EXPECT_EQ(mag["quality"]["inclination_source"], "measured");
  EXPECT_NEAR(mag["quality"]["inclination_deg"].get<double>(), truth_deg, 0.5);
  EXPECT_NEAR(j["dip"]["mean_deg"].get<double>() - 90, mag["quality"]["inclination_deg"].get<double>(), 1e-9);
  ASSERT_EQ(batch("--sensors mag --json " + js_mag + " " + in, &out), 0) << out;
  const auto m0 = nlohmann::json::parse(test::read_text(js_mag))["calibrations"][0]["quality"];
  EXPECT_EQ(m0["inclination_source"], "none");
  EXPECT_NE(out.find("assumed: no position and no dip measured"), std::string::npos) << out;
  // heading error = perpendicular error / cos(inclination): the same fit, a larger figure.
  const double cos_i = std::cos(mag["quality"]["inclination_deg"].get<double>() * M_PI / 180);
  EXPECT_NEAR(mag["quality"]["heading_error_deg"].get<double>(), m0["heading_error_deg"].get<double>() / cos_i,
              1e-6 * m0["heading_error_deg"].get<double>() / cos_i);
}

}  // namespace
}  // namespace imucal
