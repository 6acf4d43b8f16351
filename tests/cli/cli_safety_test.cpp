// imucal-batch never destroys what an output path points at, nor an input.
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstring>
#include <filesystem>
#include <thread>

#include "imucal/imucal.hpp"
#include "simulate.hpp"
#include "support/test_util.hpp"

namespace imucal {
namespace {

namespace fs = std::filesystem;
const std::string kExe = IMUCAL_BATCH_EXE;

int batch(const std::string& args, std::string* out) { return test::run(kExe + " " + args, out); }

fs::path fresh_dir(const std::string& name) {
  const fs::path d = test::tmp_path(name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// The bundled sample session: accel and mag, calibrates.
std::string sample_csv(const fs::path& dir, const std::string& name = "in.csv") {
  const fs::path p = dir / name;
  fs::copy_file(fs::path(IMUCAL_SOURCE_DIR) / "data" / "sample_session.csv", p);
  return p.string();
}

bool is_char_device(const std::string& p) {
  struct stat st {};
  return ::lstat(p.c_str(), &st) == 0 && S_ISCHR(st.st_mode);
}

TEST(CliSafety, JsonThroughASymlinkWritesTheTarget) {
  const fs::path d = fresh_dir("safe_symlink");
  const std::string in = sample_csv(d);
  fs::create_directories(d / "results");
  fs::create_symlink("results/r.json", d / "r.json");
  std::string out;
  ASSERT_EQ(batch("--json " + (d / "r.json").string() + " " + in, &out), 0) << out;
  EXPECT_TRUE(fs::is_symlink(d / "r.json"));
  EXPECT_EQ(nlohmann::json::parse(test::read_text((d / "results" / "r.json").string()))["calibrations"].size(), 2u);
}

TEST(CliSafety, JsonToAFifoIsStreamedAndTheFifoStays) {
  const fs::path d = fresh_dir("safe_fifo");
  const std::string in = sample_csv(d), f = (d / "pipe").string();
  ASSERT_EQ(::mkfifo(f.c_str(), 0600), 0);
  std::string got;
  std::thread reader([&] { got = test::read_text(f); });
  std::string out;
  EXPECT_EQ(batch("--json " + f + " --report " + f + ".html " + in, &out), 0) << out;
  reader.join();
  EXPECT_EQ(nlohmann::json::parse(got)["calibrations"].size(), 2u);
  struct stat st {};
  ASSERT_EQ(::lstat(f.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode));
}

TEST(CliSafety, JsonToACharacterDeviceLeavesTheDevice) {
  if (::geteuid() != 0) GTEST_SKIP() << "mknod needs root";
  const fs::path d = fresh_dir("safe_chardev");
  const std::string in = sample_csv(d), dev = (d / "null").string();
  ASSERT_EQ(::mknod(dev.c_str(), S_IFCHR | 0666, makedev(1, 3)), 0) << std::strerror(errno);
  fs::create_symlink(dev, d / "null-link");
  std::string out;
  EXPECT_EQ(batch("--json " + dev + " --report " + (d / "null-link").string() + " " + in, &out), 0) << out;
  EXPECT_TRUE(is_char_device(dev));
  EXPECT_TRUE(fs::is_symlink(d / "null-link"));
  EXPECT_TRUE(is_char_device("/dev/null"));
}

TEST(CliSafety, DashIsStandardOutputAndHoldsOnlyTheJson) {
  const fs::path d = fresh_dir("safe_stdout");
  const std::string in = sample_csv(d), err = (d / "err.txt").string();
  std::string out;
  ASSERT_EQ(test::run("(" + kExe + " --json - " + in + " 2>" + err + ")", &out), 0) << test::read_text(err);
  EXPECT_EQ(nlohmann::json::parse(out)["calibrations"].size(), 2u);
  EXPECT_NE(test::read_text(err).find("accel0: model diag_k"), std::string::npos);  // the table went to stderr
  EXPECT_EQ(batch("--out - " + in, &out), 2);
  EXPECT_NE(out.find("--out takes a folder"), std::string::npos) << out;
}

TEST(CliSafety, OutputsThatAreInputsAreRefusedAndTheInputKept) {
  const fs::path d = fresh_dir("safe_inputs");
  const std::string in = sample_csv(d), before = test::read_text(in);
  std::string out;
  EXPECT_EQ(batch("--json " + in + " " + in, &out), 2);
  EXPECT_NE(out.find("--json " + in + " is the same file as input " + in), std::string::npos) << out;
  EXPECT_EQ(batch("--report " + in + " " + in, &out), 2);
  EXPECT_NE(out.find("--report " + in + " is the same file as input " + in), std::string::npos) << out;
  fs::create_symlink(in, d / "alias.json");
  EXPECT_EQ(batch("--json " + (d / "alias.json").string() + " " + in, &out), 2) << out;
  // A derived output: --export px4 writes <stem>.params beside the JSON.
  const std::string params_named = sample_csv(d, "p.params");
  EXPECT_EQ(batch("--export px4 --json " + (d / "p.json").string() + " " + params_named, &out), 2);
  EXPECT_NE(out.find("--export px4 " + params_named + " is the same file as input"), std::string::npos) << out;
  EXPECT_EQ(batch("--decal-params " + params_named + " --json " + params_named + " " + in, &out), 2) << out;
  EXPECT_EQ(batch("--json " + (d / "r.out").string() + " --report " + (d / "r.out").string() + " " + in, &out), 2);
  EXPECT_NE(out.find("are the same file"), std::string::npos) << out;
  EXPECT_EQ(test::read_text(in), before);
  EXPECT_FALSE(fs::exists(d / "r.out"));
}

TEST(CliSafety, UnwritableOutputFailsBeforeAnyWork) {
  const fs::path d = fresh_dir("safe_unwritable");
  const std::string in = sample_csv(d);
  std::string out;
  EXPECT_EQ(batch("--json /proc/nope/r.json " + in, &out), 2);
  EXPECT_NE(out.find("/proc/nope/r.json: cannot write in the folder /proc/nope"), std::string::npos) << out;
  EXPECT_EQ(out.find("accel0"), std::string::npos) << out;  // nothing was calibrated
}

}  // namespace
}  // namespace imucal

namespace imucal {
namespace {

// A CSV whose row 201 has invalid UTF-8 in ax: its warning quotes those bytes.
std::string bad_utf8_csv(const fs::path& dir, const std::string& name) {
  const std::string p = sample_csv(dir, name);
  std::string s = test::read_text(p);
  std::size_t pos = 0;
  for (int i = 0; i < 200; ++i) pos = s.find('\n', pos + 1);
  const std::size_t e = s.find(',', pos + 1);
  s.replace(e + 1, s.find(',', e + 1) - e - 1, "\xff\xfe\xc3");
  test::write_text(p, s);
  return p;
}

bool has_utf8_warning(const nlohmann::json& j) {
  for (const auto& w : j["warnings"])
    if (w.get<std::string>() == kUtf8ReplacedWarning) return true;
  return false;
}

TEST(CliSafety, InvalidUtf8IsReplacedAndWarnedNotAnAbort) {
  const fs::path d = fresh_dir("safe_utf8");
  const std::string bad = bad_utf8_csv(d, "bad.csv"), good = sample_csv(d, "good.csv");
  std::string out;
  EXPECT_EQ(batch("--json " + (d / "r.json").string() + " " + bad, &out), 0) << out;
  EXPECT_NE(out.find(std::string("warning: ") + kUtf8ReplacedWarning), std::string::npos) << out;
  const auto j = nlohmann::json::parse(test::read_text((d / "r.json").string()));
  EXPECT_TRUE(has_utf8_warning(j));
  EXPECT_NE(j.dump().find("\xef\xbf\xbd"), std::string::npos);  // U+FFFD
  EXPECT_EQ(batch("--list --json " + (d / "l.json").string() + " " + bad, &out), 0) << out;
  EXPECT_TRUE(has_utf8_warning(nlohmann::json::parse(test::read_text((d / "l.json").string()))));
  // With --jobs 2 the other input is still done.
  EXPECT_EQ(batch("--jobs 2 --list --out " + (d / "many").string() + " " + bad + " " + good, &out), 0) << out;
  EXPECT_TRUE(fs::exists(d / "many" / "good.json"));
  EXPECT_TRUE(fs::exists(d / "many" / "bad.json"));
}

}  // namespace
}  // namespace imucal

namespace imucal {
namespace {

TEST(CliSafety, FifoInputsAreRefusedAtOnceNotWaitedFor) {
  const fs::path d = fresh_dir("safe_fifo_in");
  const std::string f = (d / "f").string(), in = sample_csv(d);
  ASSERT_EQ(::mkfifo(f.c_str(), 0600), 0);
  std::string out;
  // `timeout` turns a hang into 124.
  EXPECT_EQ(test::run("timeout 20 " + kExe + " " + f, &out), 1) << out;
  EXPECT_NE(out.find(f + ": is a FIFO, not a regular file"), std::string::npos) << out;
  EXPECT_EQ(test::run("timeout 20 " + kExe + " --decal-params " + f + " " + in, &out), 2) << out;
  EXPECT_NE(out.find(f + ": is a FIFO, not a regular file"), std::string::npos) << out;
  EXPECT_EQ(test::run("timeout 20 " + kExe + " --gyro-file " + f + " " + in, &out), 1) << out;
  EXPECT_NE(out.find("is a FIFO"), std::string::npos) << out;
}

}  // namespace
}  // namespace imucal

namespace imucal {
namespace {

TEST(CliSafety, EveryOptionIsCheckedNotIgnored) {
  const fs::path d = fresh_dir("safe_options");
  const std::string in = sample_csv(d);
  struct Case {
    std::string args, says;
  };
  const std::vector<Case> cases = {
      {"--field-gauss 0", "--field-gauss 0 is out of range"},
      {"--field-gauss nan", "--field-gauss nan is out of range"},
      {"--gravity 1e308", "--gravity 1e+308 is out of range"},
      {"--gravity -9.8", "--gravity -9.8 is out of range"},
      // Physical ranges, not merely positive: 1e6 gave an RMS of 1066 m/s^2 that "PX4 would accept".
      {"--gravity 1e6", "--gravity 1000000 is out of range: must be >= 1 and <= 30 m/s^2"},
      {"--gravity 0.5", "--gravity 0.5 is out of range"},
      {"--field-gauss 1e6", "--field-gauss 1000000 is out of range: must be >= 0.1 and <= 1 gauss"},
      {"--field-gauss 0.01", "--field-gauss 0.01 is out of range"},
      {"--window 1e-9", "--window 1e-09 is out of range: must be >= 0.05"},
      {"--decal-instance -1 --decal-params " + in, "--decal-instance -1 is out of range"},
      {"--decal-instance 1", "--decal-instance goes with --decal-params"},
      {"--alt-m 500", "--alt-m goes with --lat and --lon"},
      {"--window inf", "--window inf is out of range"},
      {"--min-hold -1", "--min-hold -1 is out of range"},
      {"--robust-scale nan", "--robust-scale nan is out of range"},
      {"--period -0.01", "--period -0.01 is out of range"},
      {"--max-iterations 0", "--max-iterations 0 is out of range"},
      {"--sysid 300", "--sysid 300 is out of range"},
      {"--lat 95 --lon 8", "latitude 95.000000 is outside -90..90"},
  };
  std::string out;
  for (const Case& c : cases) {
    EXPECT_EQ(batch(c.args + " " + in, &out), 2) << c.args << "\n" << out;
    EXPECT_NE(out.find(c.says), std::string::npos) << c.args << "\n" << out;
    EXPECT_EQ(out.find("accel0"), std::string::npos) << c.args;  // refused before any work
  }
  // Reader options for another format fail that input, naming the option.
  EXPECT_EQ(batch("--var AccRaw " + in, &out), 1);
  EXPECT_NE(out.find(in + ": FAILED: " + in + ": --var AccRaw applies to MATLAB .mat files; this input is csv"), std::string::npos) << out;
  EXPECT_EQ(batch("--sysid 1 " + in, &out), 1);
  EXPECT_NE(out.find("--sysid/--compid applies to MAVLink tlogs"), std::string::npos) << out;
  // --date without a position says it did nothing.
  EXPECT_EQ(batch("--date 2026-06-01 --json " + (d / "r.json").string() + " " + in, &out), 0) << out;
  EXPECT_NE(test::read_text((d / "r.json").string()).find("--date is unused"), std::string::npos);
}

}  // namespace
}  // namespace imucal
