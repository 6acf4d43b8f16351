// imucal-batch as a user runs it: exit codes, messages naming file and position, no partial
// or temporary output files.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <array>
#include <filesystem>
#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <fstream>
#include <set>

#include <fmt/format.h>

#include "imucal/imucal.hpp"
#include "simulate.hpp"
#include "support/test_util.hpp"

namespace imucal {
namespace {

namespace fs = std::filesystem;
const std::string kExe = IMUCAL_BATCH_EXE;

std::string csv_of(const std::vector<Sample>& all, bool with_mag = true) {
  const std::size_t n = all.size() / 3;
  std::string s = with_mag ? "t,ax,ay,az,gx,gy,gz,mx,my,mz\n" : "t,ax,ay,az,gx,gy,gz\n";
  char line[400];
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 &a = all[i].value, &g = all[n + i].value, &m = all[2 * n + i].value;
    if (with_mag) {
      std::snprintf(line, sizeof line, "%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", all[i].t_us * 1e-6, a.x(),
                    a.y(), a.z(), g.x(), g.y(), g.z(), m.x(), m.y(), m.z());
    } else {
      std::snprintf(line, sizeof line, "%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", all[i].t_us * 1e-6, a.x(), a.y(), a.z(),
                    g.x(), g.y(), g.z());
    }
    s += line;
  }
  return s;
}

std::string good_csv() {
  static const std::string s = csv_of(sim::simulate_recording(sim::example_truth(), sim::course_directions(), {}));
  return s;
}

int batch(const std::string& args, std::string* out) { return test::run(kExe + " " + args, out); }

TEST(Cli, HelpVersionAndUsageErrors) {
  std::string out;
  EXPECT_EQ(batch("--help", &out), 0);
  EXPECT_NE(out.find("Examples"), std::string::npos);
  EXPECT_NE(out.find("--accel-model"), std::string::npos);
  EXPECT_EQ(batch("--version", &out), 0);
  EXPECT_NE(out.find(std::string(version())), std::string::npos);
  EXPECT_EQ(batch("", &out), 2);
  EXPECT_EQ(batch("--accel-model nope x.csv", &out), 2);
  EXPECT_NE(out.find("known: diag_k, misalign, ellipsoid"), std::string::npos) << out;
  EXPECT_EQ(batch("--json a.json x.csv y.csv", &out), 2);
  EXPECT_EQ(batch("--bogus-flag x.csv", &out), 2);
}

TEST(Cli, CalibratesACsvAndWritesTheDocumentedJson) {
  const std::string in = test::tmp_path("good.csv"), js = test::tmp_path("good.json");
  test::write_text(in, good_csv());
  std::string out;
  ASSERT_EQ(batch("--json " + js + " " + in, &out), 0) << out;
  EXPECT_NE(out.find("accel0: model diag_k"), std::string::npos) << out;
  EXPECT_NE(out.find("mag0: model ellipsoid"), std::string::npos) << out;
  const auto j = nlohmann::json::parse(test::read_text(js));
  for (const char* k : {"imucal_version", "input", "format", "warnings", "calibrations"}) EXPECT_TRUE(j.contains(k)) << k;
  ASSERT_EQ(j["calibrations"].size(), 2u);
  for (const auto& c : j["calibrations"]) {
    for (const char* k : {"sensor", "instance", "model", "solver", "M", "b", "params", "sigma", "target", "normalized",
                          "residual", "iterations", "termination", "cost_history", "points"}) {
      EXPECT_TRUE(c.contains(k)) << k;
    }
    EXPECT_EQ(c["M"].size(), 3u);
    EXPECT_TRUE(c["residual"].contains("before") && c["residual"]["after"].contains("rms") && c["residual"].contains("n"));
  }
  const sim::Truth t = sim::example_truth();
  const auto& mag = j["calibrations"][1];
  EXPECT_EQ(mag["sensor"], "mag");
  EXPECT_EQ(mag["normalized"], true);
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(mag["b"][a].get<double>(), t.mag.b(a), 2e-3);
}

TEST(Cli, EmptyMissingAndForeignFilesGetClearErrorsAndNoOutput) {
  const std::string empty = test::tmp_path("empty.csv"), png = test::tmp_path("pic.csv"), js = test::tmp_path("none.json");
  test::write_text(empty, "");
  test::write_text(png, std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16));
  fs::remove(js);
  std::string out;
  EXPECT_EQ(batch("--json " + js + " " + empty, &out), 1);
  EXPECT_NE(out.find(empty + ": the file is empty"), std::string::npos) << out;
  EXPECT_EQ(batch("--json " + js + " " + png, &out), 1);
  EXPECT_NE(out.find("unrecognised format"), std::string::npos) << out;
  EXPECT_EQ(batch("--json " + js + " /nonexistent/file.csv", &out), 1);
  EXPECT_NE(out.find("/nonexistent/file.csv: cannot open"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(js));
}

TEST(Cli, CsvWithAByteOrderMarkCalibratesAsWithout) {
  const std::string plain = test::tmp_path("plain.csv"), bom = test::tmp_path("bom.csv");
  const std::string pj = test::tmp_path("plain.json"), bj = test::tmp_path("bom.json");
  test::write_text(plain, good_csv());
  test::write_text(bom, "\xEF\xBB\xBF" + good_csv());
  std::string out;
  ASSERT_EQ(batch("--json " + pj + " " + plain, &out), 0) << out;
  ASSERT_EQ(batch("--json " + bj + " " + bom, &out), 0) << out;
  EXPECT_EQ(out.find("no t column"), std::string::npos) << out;
  const auto a = nlohmann::json::parse(test::read_text(pj)), b = nlohmann::json::parse(test::read_text(bj));
  EXPECT_EQ(a["warnings"], b["warnings"]);
  ASSERT_EQ(a["calibrations"].size(), b["calibrations"].size());
  for (std::size_t k = 0; k < a["calibrations"].size(); ++k) {
    EXPECT_EQ(a["calibrations"][k]["M"], b["calibrations"][k]["M"]);
    EXPECT_EQ(a["calibrations"][k]["b"], b["calibrations"][k]["b"]);
  }
}

// The row of `csv` at time t_s gets `value` in column `col` (1 = ax).
std::string with_spike(std::string csv, double t_s, int col, const std::string& value) {
  std::size_t pos = csv.find('\n') + 1;
  while (pos < csv.size() && std::stod(csv.substr(pos, csv.find(',', pos) - pos)) < t_s) pos = csv.find('\n', pos) + 1;
  std::size_t b = pos;
  for (int k = 0; k < col; ++k) b = csv.find(',', b) + 1;
  return csv.replace(b, csv.find_first_of(",\n", b) - b, value);
}

TEST(Cli, ImpossibleReadingsBetweenHoldsAreRejectedCountedAndLeaveTheCalibration) {
  const std::string plain = test::tmp_path("nospike.csv"), spiked = test::tmp_path("spiked.csv");
  const std::string pj = test::tmp_path("nospike.json"), sj = test::tmp_path("spiked.json");
  test::write_text(plain, good_csv());
  std::string out;
  ASSERT_EQ(batch("--json " + pj + " " + plain, &out), 0) << out;
  const auto a = nlohmann::json::parse(test::read_text(pj));
  const auto& holds = a["calibrations"][0]["still_detection"]["holds"];
  ASSERT_GE(holds.size(), 6u);
  auto between = [&](int k) { return 0.5e-6 * (holds[k]["t_end_us"].get<double>() + holds[k + 1]["t_begin_us"].get<double>()); };
  std::string csv = with_spike(good_csv(), between(1), 1, "1e308");  // ax
  csv = with_spike(csv, between(4), 3, "1e30");                      // az
  csv = with_spike(csv, between(2), 7, "1e308");                     // mx
  test::write_text(spiked, csv);
  ASSERT_EQ(batch("--json " + sj + " " + spiked, &out), 0) << out;
  EXPECT_NE(out.find("accel0: 2 impossible readings of"), std::string::npos) << out;
  EXPECT_NE(out.find("mag0: 1 impossible reading of"), std::string::npos) << out;
  const auto b = nlohmann::json::parse(test::read_text(sj));
  EXPECT_EQ(b["calibrations"][0]["still_detection"]["holds"], holds);
  EXPECT_EQ(b["calibrations"][0]["rejected_readings"][0]["count"], 2);
  EXPECT_EQ(b["calibrations"][1]["rejected_readings"][0]["count"], 1);
  EXPECT_EQ(a["calibrations"][0]["rejected_readings"].size(), 0u);
  for (int c = 0; c < 2; ++c) {
    for (const auto& [name, sigma] : a["calibrations"][c]["sigma"].items()) {
      EXPECT_LE(std::abs(b["calibrations"][c]["params"][name].get<double>() - a["calibrations"][c]["params"][name].get<double>()),
                sigma.get<double>())
          << name;
    }
  }
  std::string w;
  for (const auto& x : b["warnings"]) w += x.get<std::string>() + "\n";
  EXPECT_NE(w.find("accel0: 2 impossible readings"), std::string::npos) << w;
}

TEST(Cli, TooFewOrientationsAndFrozenSensorsAreRefusedWithTheReason) {
  std::vector<Vec3> four = {Vec3(0, 0, -1), Vec3(0, 0, 1), Vec3(1, 0, 0), Vec3(0, 1, 0)};
  sim::RecordingOptions o;
  o.tumble_s = 0;
  const std::string few = test::tmp_path("few.csv");
  test::write_text(few, csv_of(sim::simulate_recording(sim::example_truth(), four, o), false));
  std::string out;
  EXPECT_EQ(batch(few, &out), 1);
  EXPECT_NE(out.find("diag_k needs at least 7 points in at least 6 distinct orientations, got 4 points in 4"), std::string::npos)
      << out;
  // Six poses: the same one requirement (it once said "diag_k has 6 parameters and needs more
  // than that many points, got 6" here and "needs >= 6 distinct orientations" with five).
  std::vector<Vec3> six = sim::course_directions();
  six.resize(6);
  test::write_text(few, csv_of(sim::simulate_recording(sim::example_truth(), six, o), false));
  EXPECT_EQ(batch(few, &out), 1);
  EXPECT_NE(out.find("diag_k needs at least 7 points in at least 6 distinct orientations, got 6 points in 6"), std::string::npos)
      << out;
  EXPECT_EQ(out.find("needs more than that many points"), std::string::npos) << out;
  const std::string frozen = test::tmp_path("frozen.csv");
  std::string s = "t,ax,ay,az\n";
  for (int i = 0; i < 500; ++i) s += std::to_string(i * 0.01) + ",0.1,0.2,-9.7\n";
  test::write_text(frozen, s);
  EXPECT_EQ(batch(frozen, &out), 1);
  EXPECT_NE(out.find("frozen: all 500 readings are identical"), std::string::npos) << out;
}

TEST(Cli, MagnetometerCapIsRefused) {
  // Samples only within 40 degrees of +z: a partial sphere.
  std::mt19937_64 rng(4);
  std::normal_distribution<double> n(0, 1);
  std::string s = "t,mx,my,mz\n";
  char line[200];
  int k = 0;
  while (k < 3000) {
    const Vec3 u = Vec3(n(rng), n(rng), n(rng)).normalized();
    if (u.z() < std::cos(40 * M_PI / 180)) continue;
    const Vec3 m = 0.5 * u + Vec3(0.1, -0.05, 0.2) + 0.002 * Vec3(n(rng), n(rng), n(rng));
    std::snprintf(line, sizeof line, "%.3f,%.9g,%.9g,%.9g\n", k * 0.01, m.x(), m.y(), m.z());
    s += line;
    ++k;
  }
  const std::string cap = test::tmp_path("cap.csv");
  test::write_text(cap, s);
  std::string out;
  EXPECT_EQ(batch(cap, &out), 1);
  EXPECT_NE(out.find("part of the sphere"), std::string::npos) << out;
}

TEST(Cli, BadRowsAreCountedInWarningsAndTheRestIsCalibrated) {
  std::string csv = good_csv();
  // Damage three rows and cut the last line short.
  std::size_t pos = 0;
  for (int i = 0; i < 200; ++i) pos = csv.find('\n', pos + 1);
  const std::size_t e = csv.find(',', pos + 1);
  csv.replace(e + 1, csv.find(',', e + 1) - e - 1, "nan");
  csv.resize(csv.size() - 4);
  const std::string in = test::tmp_path("damaged.csv"), js = test::tmp_path("damaged.json");
  test::write_text(in, csv);
  std::string out;
  ASSERT_EQ(batch("--json " + js + " " + in, &out), 0) << out;
  const auto j = nlohmann::json::parse(test::read_text(js));
  std::string w;
  for (const auto& x : j["warnings"]) w += x.get<std::string>() + "\n";
  EXPECT_NE(w.find("line 201: ax = \"nan\""), std::string::npos) << w;
  EXPECT_NE(w.find("does not end with a newline"), std::string::npos) << w;
}

// Peak resident memory of a program run to its end, kB (wait4's rusage of that process alone).
long peak_rss_kb(const std::vector<std::string>& argv, int* exit_status) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int null = ::open("/dev/null", O_WRONLY);
    ::dup2(null, 1);
    ::dup2(null, 2);
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  int st = 0;
  rusage ru{};
  ::wait4(pid, &st, 0, &ru);
  *exit_status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return ru.ru_maxrss;
}

TEST(Cli, ListStreamsABigCsvInFlatMemory) {
  // About 110 MB of CSV: read whole, as --list once did, it took 2.3 times that.
  const std::string big = test::tmp_path("big_list.csv");
  {
    std::ofstream f(big, std::ios::binary);
    f << "t,ax,ay,az,gx,gy,gz,mx,my,mz\n";
    char line[256];
    for (int i = 0; i < 1100000; ++i) {
      const double w = 0.001 * (i % 997);
      const int n = std::snprintf(line, sizeof line, "%.6f,%.7f,%.7f,%.7f,%.7f,%.7f,%.7f,%.7f,%.7f,%.7f\n", i * 0.01, 0.1 + w, -0.2 - w,
                                  -9.8 + w, w, -w, 0.5 * w, 0.2 + w, -0.1, 0.4 - w);
      f.write(line, n);
    }
  }
  ASSERT_GT(fs::file_size(big), 100u << 20);
  int status = -1;
  const long kb = peak_rss_kb({kExe, "-q", "--list", big}, &status);
  EXPECT_EQ(status, 0);
  EXPECT_LE(kb, 64 * 1024) << "peak RSS " << kb / 1024 << " MB for a " << fs::file_size(big) / 1000000 << " MB file";
  fs::remove(big);
}

TEST(Cli, ManyInputsOneFailsOthersStillWrittenNoTemporaries) {
  const fs::path dir = test::tmp_path("outdir");
  fs::remove_all(dir);
  const std::string a = test::tmp_path("a.csv"), b = test::tmp_path("b.csv");
  test::write_text(a, good_csv());
  test::write_text(b, "t,ax,ay,az\n");
  std::string out;
  EXPECT_EQ(batch("--jobs 2 --out " + dir.string() + " " + a + " " + b, &out), 1) << out;
  EXPECT_TRUE(fs::exists(dir / "a.json"));
  EXPECT_TRUE(fs::exists(dir / "b.json"));  // the failure, explained, in JSON
  const auto j = nlohmann::json::parse(test::read_text((dir / "b.json").string()));
  EXPECT_EQ(j["calibrations"].size(), 0u);
  EXPECT_GE(j["failures"].size(), 1u);
  for (const auto& f : fs::directory_iterator(dir)) EXPECT_EQ(f.path().extension(), ".json") << f.path();
}

}  // namespace
}  // namespace imucal

namespace imucal {
namespace {

std::string psp_v01(const std::vector<std::array<float, 6>>& recs) {
  std::string s = "MWLOGV01";
  const std::uint32_t t = 946684800;
  s.append(reinterpret_cast<const char*>(&t), 4);
  s.push_back(6);
  s.push_back(2);
  const std::uint16_t rec = 24;
  s.append(reinterpret_cast<const char*>(&rec), 2);
  for (const auto& r : recs) s.append(reinterpret_cast<const char*>(r.data()), 24);
  return s;
}

TEST(Cli, CoursePspFileWithFeatureChannelsAndPx4Decalibration) {
  // The course's e3_A.bin shape: accel on channels 1-3 as PX4 calibrated it, one feature
  // point per pose on channels 4-6. Decalibrating with the PX4 parameters must give back the
  // sensor's own error, which the fit then finds.
  Affine truth;
  truth.M = Vec3(0.9912, 0.9974, 0.9947).asDiagonal();
  truth.b << 0.0168, 0.2691, 0.1253;
  const Vec3 off(0.05, -0.1, 0.2), k(1.01, 0.99, 1.005);  // PX4's current calibration
  std::vector<std::array<float, 6>> recs;
  std::mt19937_64 rng(8);
  std::normal_distribution<double> n(0, 0.0005);
  for (const Pose& p : course_poses()) {
    const Vec3 raw = truth.M.inverse() * (9.8 * p.direction) - truth.b + Vec3(n(rng), n(rng), n(rng));
    const Vec3 logged = (raw - off).cwiseProduct(k);  // PX4: (raw − off) ⊙ scale
    for (int i = 0; i < 20; ++i) {
      recs.push_back({static_cast<float>(logged.x()), static_cast<float>(logged.y()), static_cast<float>(logged.z()), 0, 0, 0});
    }
    recs.push_back({0, 0, 0, static_cast<float>(logged.x()), static_cast<float>(logged.y()), static_cast<float>(logged.z())});
  }
  const std::string bin = test::tmp_path("e3_A.bin"), par = test::tmp_path("px4.params"), js = test::tmp_path("e3.json");
  test::write_text(bin, psp_v01(recs));
  test::write_text(par, "1\t1\tCAL_ACC0_XOFF\t0.05\t9\n1\t1\tCAL_ACC0_YOFF\t-0.1\t9\n1\t1\tCAL_ACC0_ZOFF\t0.2\t9\n"
                        "1\t1\tCAL_ACC0_XSCALE\t1.01\t9\n1\t1\tCAL_ACC0_YSCALE\t0.99\t9\n1\t1\tCAL_ACC0_ZSCALE\t1.005\t9\n");
  std::string out;
  ASSERT_EQ(batch("--gravity 9.8 --decal-params " + par + " --json " + js + " " + bin, &out), 0) << out;
  const auto j = nlohmann::json::parse(test::read_text(js));
  EXPECT_EQ(j["format"], "psp");
  const auto& c = j["calibrations"][0];
  EXPECT_EQ(c["points"].size(), 10u);
  EXPECT_TRUE(c["residual"].contains("autopilot"));
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(c["M"][a][a].get<double>(), truth.M(a, a), 2e-4);
    EXPECT_NEAR(c["b"][a].get<double>(), truth.b(a), 2e-3);  // float32 storage and noise
  }
  EXPECT_EQ(c["points"][0]["label"], "up");
  EXPECT_EQ(c["points"][4]["label"], "forward");
}

TEST(Cli, DecalParamsOfSeveralVehiclesNeedsDecalSysidAndSaysWhichValuesItUsed) {
  // The same course file as above; vehicle 2's lines hold the calibration PX4 applied, vehicle
  // 1's another one. Without a choice the run is refused; with --decal-sysid 2 it recovers the truth.
  Affine truth;
  truth.M = Vec3(0.9912, 0.9974, 0.9947).asDiagonal();
  truth.b << 0.0168, 0.2691, 0.1253;
  const Vec3 off(0.05, -0.1, 0.2), k(1.01, 0.99, 1.005);
  std::vector<std::array<float, 6>> recs;
  for (const Pose& p : course_poses()) {
    const Vec3 logged = (truth.M.inverse() * (9.8 * p.direction) - truth.b - off).cwiseProduct(k);
    for (int i = 0; i < 20; ++i) recs.push_back({static_cast<float>(logged.x()), static_cast<float>(logged.y()), static_cast<float>(logged.z()), 0, 0, 0});
    recs.push_back({0, 0, 0, static_cast<float>(logged.x()), static_cast<float>(logged.y()), static_cast<float>(logged.z())});
  }
  const std::string bin = test::tmp_path("e3_two.bin"), par = test::tmp_path("two.params"), js = test::tmp_path("e3_two.json");
  test::write_text(bin, psp_v01(recs));
  std::string text;
  const char* names[] = {"XOFF", "YOFF", "ZOFF", "XSCALE", "YSCALE", "ZSCALE"};
  const double v2[] = {off.x(), off.y(), off.z(), k.x(), k.y(), k.z()};
  for (int i = 0; i < 6; ++i) text += fmt::format("1\t1\tCAL_ACC0_{}\t{}\t9\n", names[i], i < 3 ? 0.0 : 1.0);
  for (int i = 0; i < 6; ++i) text += fmt::format("2\t1\tCAL_ACC0_{}\t{:.9g}\t9\n", names[i], v2[i]);
  test::write_text(par, text);
  std::string out;
  EXPECT_EQ(batch("--gravity 9.8 --decal-params " + par + " --json " + js + " " + bin, &out), 2);
  EXPECT_NE(out.find(par + " holds the parameters of vehicles 1 and 2: choose one with --decal-sysid N"), std::string::npos) << out;
  EXPECT_EQ(batch("--decal-sysid 2 " + bin, &out), 2);
  EXPECT_NE(out.find("--decal-sysid goes with --decal-params"), std::string::npos) << out;
  ASSERT_EQ(batch("--gravity 9.8 --decal-sysid 2 --decal-params " + par + " --json " + js + " " + bin, &out), 0) << out;
  EXPECT_NE(out.find("undone with " + par + ", vehicle 2 (px4 formulas): CAL_ACC0_XOFF = 0.05 (line 7);"), std::string::npos) << out;
  const auto j = nlohmann::json::parse(test::read_text(js));
  const auto& c = j["calibrations"][0];
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(c["M"][a][a].get<double>(), truth.M(a, a), 2e-4);
    EXPECT_NEAR(c["b"][a].get<double>(), truth.b(a), 2e-3);
  }
  const auto& d = j["decal_params"];
  EXPECT_EQ(d["file"], par);
  EXPECT_EQ(d["vehicle"], 2);
  EXPECT_EQ(d["firmware"], "px4");
  ASSERT_EQ(d["values"].size(), 6u);
  for (int i = 0; i < 6; ++i) {
    EXPECT_DOUBLE_EQ(d["values"][std::string("CAL_ACC0_") + names[i]].get<double>(), v2[i]) << names[i];
    EXPECT_EQ(d["lines"][std::string("CAL_ACC0_") + names[i]], 7 + i);
  }
}

// A PX4 tlog: HEARTBEAT, then SCALED_IMU records (still, level).
std::string px4_tlog(int n) {
  std::string t;
  auto rec = [&](std::uint64_t ts, const std::vector<std::uint8_t>& frame) {
    for (int b = 7; b >= 0; --b) t.push_back(static_cast<char>((ts >> (8 * b)) & 0xFF));
    t.append(reinterpret_cast<const char*>(frame.data()), frame.size());
  };
  rec(1000, mavlink::encode(2, 0, 1, 1, 0, std::vector<std::uint8_t>{0, 0, 0, 0, 2, 12, 1, 3, 3}));
  for (int i = 0; i < n; ++i) {
    std::vector<std::uint8_t> p(22, 0);
    const std::uint32_t time_boot_ms = 5000 + 10 * static_cast<std::uint32_t>(i);
    std::memcpy(p.data(), &time_boot_ms, 4);
    const std::int16_t v[9] = {0, 0, -1000, 0, 0, 0, 200, 0, 400};
    std::memcpy(p.data() + 4, v, sizeof v);
    rec(2000 + 10000u * static_cast<std::uint64_t>(i), mavlink::encode(2, static_cast<std::uint8_t>(i), 1, 1, 26, p));
  }
  return t;
}

TEST(Cli, DecalParamsOfAnotherFirmwareThanTheLogIsWarnedAbout) {
  const std::string log = test::tmp_path("px4.tlog"), par = test::tmp_path("ap.param"), js = test::tmp_path("px4_ap.json");
  test::write_text(log, px4_tlog(300));
  test::write_text(par, "INS_ACCOFFS_X 0.1\nINS_ACCOFFS_Y 0\nINS_ACCOFFS_Z 0\n");
  std::string out;
  batch("--sensors accel --decal-params " + par + " --json " + js + " " + log, &out);
  const auto j = nlohmann::json::parse(test::read_text(js));
  std::string w;
  for (const auto& x : j["warnings"]) w += x.get<std::string>() + "\n";
  EXPECT_NE(w.find("--decal-params " + par + " holds ArduPilot parameters, but this log is from PX4"), std::string::npos) << w;
  EXPECT_EQ(j["decal_params"]["firmware"], "ardupilot");
  EXPECT_DOUBLE_EQ(j["decal_params"]["values"]["INS_ACCOFFS_X"].get<double>(), 0.1);
}

TEST(Cli, RobustLossListsTheOutliersAndKeepsTheFit) {
  // A tumble with 2 % of the samples disturbed (a screwdriver passing by).
  std::mt19937_64 rng(12);
  const Affine truth = sim::example_truth().mag;
  std::vector<Vec3> v = sim::simulate_mag_sphere(truth, 3000, 0.5, 0.002, rng);
  for (std::size_t i = 0; i < v.size(); i += 50) v[i] += Vec3(0.15, -0.1, 0.12);
  std::string s = "t,mx,my,mz\n";
  char line[160];
  for (std::size_t i = 0; i < v.size(); ++i) {
    std::snprintf(line, sizeof line, "%.3f,%.9g,%.9g,%.9g\n", i * 0.01, v[i].x(), v[i].y(), v[i].z());
    s += line;
  }
  const std::string in = test::tmp_path("outliers.csv"), plain = test::tmp_path("plain.json"), rob = test::tmp_path("robust.json");
  test::write_text(in, s);
  std::string out;
  ASSERT_EQ(batch("--field-gauss 0.5 --json " + plain + " " + in, &out), 0) << out;
  ASSERT_EQ(batch("--field-gauss 0.5 --robust cauchy --json " + rob + " " + in, &out), 0) << out;
  const auto p = nlohmann::json::parse(test::read_text(plain))["calibrations"][0];
  const auto r = nlohmann::json::parse(test::read_text(rob))["calibrations"][0];
  double err_plain = 0, err_robust = 0;
  for (int a = 0; a < 3; ++a) {
    err_plain += std::pow(p["b"][a].get<double>() - truth.b(a), 2);
    err_robust += std::pow(r["b"][a].get<double>() - truth.b(a), 2);
  }
  EXPECT_LT(std::sqrt(err_robust), 1e-3);
  EXPECT_LT(err_robust * 10, err_plain);
  // Every injected outlier that changes the magnitude visibly (a disturbance across the field
  // direction cannot be seen by any magnitude fit) is among the most down-weighted points.
  std::set<std::size_t> worst;
  for (std::size_t i = 0; i < 60 && i < r["down_weighted"].size(); ++i) worst.insert(r["down_weighted"][i]["index"].get<std::size_t>());
  int visible = 0;
  for (std::size_t i = 0; i < v.size(); i += 50) {
    if (std::abs(truth.apply(v[i]).norm() - 0.5) < 10 * 0.002) continue;
    ++visible;
    EXPECT_TRUE(worst.count(i)) << "outlier " << i << " not listed";
  }
  EXPECT_GT(visible, 40);
}

}  // namespace
}  // namespace imucal

namespace imucal {
namespace {

TEST(Cli, ExportWritesBothFirmwareFilesBesideTheJson) {
  const fs::path dir = test::tmp_path("exports");
  fs::remove_all(dir);
  const std::string in = test::tmp_path("exp.csv");
  test::write_text(in, good_csv());
  std::string out;
  // The input right after --export must stay an input (not be taken for a second exporter).
  ASSERT_EQ(batch("--out " + dir.string() + " --export px4 --export ardupilot " + in, &out), 0) << out;
  EXPECT_TRUE(fs::exists(dir / "exp.params"));
  EXPECT_TRUE(fs::exists(dir / "exp.param"));
  EXPECT_TRUE(fs::exists(dir / "exp.json"));
  auto p = parse_param_text(test::read_text((dir / "exp.params").string()), "exp.params");
  ASSERT_TRUE(p) << p.error().message;
  EXPECT_TRUE(p->count("CAL_ACC0_XOFF") && p->count("CAL_MAG0_ZODIAG"));
  // A comma list, as --help shows it ("--export TEXT ..." suggested "--export px4 ardupilot",
  // which reads ardupilot as an input file).
  fs::remove_all(dir);
  ASSERT_EQ(batch("--out " + dir.string() + " --export px4,ardupilot " + in, &out), 0) << out;
  EXPECT_TRUE(fs::exists(dir / "exp.params") && fs::exists(dir / "exp.param"));
  ASSERT_EQ(batch("--help", &out), 0);
  EXPECT_NE(out.find("--export FIRMWARE[,FIRMWARE]"), std::string::npos) << out;
  EXPECT_EQ(out.find("--export TEXT ..."), std::string::npos) << out;
}

}  // namespace
}  // namespace imucal
