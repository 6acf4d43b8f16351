// The ULog reader's direct decode of PX4's usual sensor_* layout must say to the sink exactly
// what the field-by-field decode says: every callback, its arguments bit for bit, in the same
// order. Compared on the real ULogs, on simulated ones, whole and in odd-sized chunks, and on
// truncated and corrupted copies. And read_file (which maps files larger than its first chunk)
// must say what the reader says when it is handed the bytes.
#include <gtest/gtest.h>
#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "imucal/imucal.hpp"
#include "plugins/readers/ulog/ulog.hpp"

namespace imucal {
namespace {

namespace fs = std::filesystem;

// Every callback as a line; doubles as hex floats (exact).
class CallLog final : public SampleSink {
 public:
  std::vector<std::string> lines;
  void add(std::string s) { lines.push_back(std::move(s)); }
  static std::string id(SensorId i) { return fmt::format("{}{}", static_cast<int>(i.kind), i.instance); }
  void on_format(std::string_view f) override { add(fmt::format("format {}", f)); }
  void on_sample(const Sample& s) override { add(fmt::format("sample {} {} {:a} {:a} {:a}", s.t_us, id(s.id), s.value.x(), s.value.y(), s.value.z())); }
  void on_samples(std::span<const Sample> v) override {
    for (const Sample& s : v) on_sample(s);
  }
  void on_size_hint(std::size_t n) override { add(fmt::format("hint {}", n)); }
  void on_feature(const GivenFeature& f) override { add(fmt::format("feature {} {:a}", id(f.id), f.mean.x())); }
  void on_stream(const StreamInfo& i) override {
    add(fmt::format("stream {} {} {} {} {}", id(i.id), i.source, i.source_instance, i.device_id, i.calibrated));
  }
  void on_fix(const GeoFix& f) override {
    add(fmt::format("fix {} {:a} {:a} {:a} {} {} {}", f.t_us, f.lat_deg, f.lon_deg, f.alt_m, f.fix_type, f.source, f.utc_us));
  }
  void on_temperature(const TemperatureReading& r) override { add(fmt::format("temp {} {} {:a}", r.t_us, id(r.id), r.temp_degc)); }
  void on_baro(const BaroReading& r) override {
    add(fmt::format("baro {} {} {} {:a} {:a}", r.t_us, r.instance, r.device_id, r.pressure_pa, r.temp_degc));
  }
  void on_attitude(const AttitudeSample& a) override {
    const auto& q = a.body_to_ned;
    add(fmt::format("att {} {:a} {:a} {:a} {:a} {}", a.t_us, q.w(), q.x(), q.y(), q.z(), a.source));
  }
  void on_current(const CurrentSample& c) override { add(fmt::format("current {} {:a}", c.t_us, c.current_a)); }
  void on_throttle(const ThrottleSample& t) override { add(fmt::format("throttle {} {:a}", t.t_us, t.throttle)); }
  void on_info(std::string_view k, std::string_view v) override { add(fmt::format("info {}={}", k, v)); }
  void on_param(std::string_view n, double v) override { add(fmt::format("param {}={:a}", n, v)); }
  void on_error(std::string_view m, bool r) override { add(fmt::format("error {} {}", r, m)); }
};

const Registry& registry() {
  static const Registry reg = Registry::with_builtins();
  return reg;
}

// packed false: every field through the general decode (the reference).
std::vector<std::string> calls(const std::string& bytes, bool packed, std::size_t chunk, const std::string& reader = "ulog") {
  CallLog log;
  ReaderOptions o;
  o.input_bytes = bytes.size();
  set_ulog_packed_decode_for_tests(packed);
  auto r = (*registry().reader(reader))->create(log, o);
  set_ulog_packed_decode_for_tests(true);
  const auto* p = reinterpret_cast<const std::byte*>(bytes.data());
  for (std::size_t at = 0; at < bytes.size(); at += chunk) r->feed(std::span<const std::byte>(p + at, std::min(chunk, bytes.size() - at)));
  r->finish();
  return log.lines;
}

void expect_same(const std::vector<std::string>& want, const std::vector<std::string>& got, const std::string& what) {
  const std::size_t n = std::min(want.size(), got.size());
  std::size_t i = 0;
  while (i < n && want[i] == got[i]) ++i;
  if (i == n && want.size() == got.size()) return;
  ADD_FAILURE() << what << ": callback " << i << " of " << want.size() << " differs: reference '" << (i < want.size() ? want[i] : "(none)")
                << "', new '" << (i < got.size() ? got[i] : "(none)") << "' (" << got.size() << " callbacks)";
}

// Whole and in odd-sized chunks (so that chunks end inside messages).
void check_file(const std::string& bytes, const std::string& name) {
  const std::vector<std::string> ref = calls(bytes, false, bytes.size());
  ASSERT_FALSE(ref.empty());
  expect_same(ref, calls(bytes, false, 4093), name + " field by field, 4093-byte chunks");  // the reference is chunk-proof
  expect_same(ref, calls(bytes, true, bytes.size()), name + " whole");
  expect_same(ref, calls(bytes, true, 997), name + " in 997-byte chunks");
  expect_same(ref, calls(bytes, true, 65537), name + " in 65537-byte chunks");
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

std::vector<fs::path> real_ulogs() {
  std::vector<fs::path> v;
  const fs::path dir = fs::path(IMUCAL_SHARED_DATA) / "logs" / "ulog";
  if (!fs::is_directory(dir)) return v;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".ulg") v.push_back(e.path());
  std::sort(v.begin(), v.end());
  return v;
}

std::string simulated(const std::string& args, const std::string& name) {
  const fs::path out = fs::path(IMUCAL_TEST_TMP) / name;
  const fs::path sim = fs::path(IMUCAL_BATCH_EXE).parent_path().parent_path() / "imucal-sim" / "imucal-sim";
  const std::string cmd = fmt::format("{} -o {} {} > /dev/null 2>&1", sim.string(), out.string(), args);
  if (std::system(cmd.c_str()) != 0) return {};
  return slurp(out);
}

TEST(UlogPacked, RealLogsGiveTheSameCallbacks) {
  const auto logs = real_ulogs();
  if (logs.empty()) GTEST_SKIP() << "no shared ULogs at " << IMUCAL_SHARED_DATA;
  for (const fs::path& p : logs) check_file(slurp(p), p.filename().string());
}

TEST(UlogPacked, SimulatedLogsGiveTheSameCallbacks) {
  // A calibration recording, a warm-up (temperatures, baro) and a flight (attitude, battery, GPS).
  for (const auto& [args, name] : {std::pair<std::string, std::string>{"--ulog-mb 3", "blocks_sim.ulg"},
                                   {"--warmup 120 --rate 50", "blocks_warm.ulg"},
                                   {"--flight 120", "blocks_flight.ulg"},
                                   {"--flight 60 --flight-interference throttle --flight-throttle-log actuator_outputs", "blocks_outputs.ulg"}}) {
    const std::string bytes = simulated(args, name);
    ASSERT_GT(bytes.size(), 10000u) << args;
    check_file(bytes, name);
  }
}

TEST(UlogPacked, TruncatedAndCorruptedCopiesGiveTheSameCallbacks) {
  std::vector<std::pair<std::string, std::string>> files;
  for (const fs::path& p : real_ulogs()) files.emplace_back(slurp(p), p.filename().string());
  files.emplace_back(simulated("--ulog-mb 1", "blocks_bad.ulg"), "simulated");
  std::mt19937 rng(16);
  for (const auto& [bytes, name] : files) {
    ASSERT_GT(bytes.size(), 1000u) << name;
    for (int k = 0; k < 3; ++k) {
      const std::size_t cut = std::uniform_int_distribution<std::size_t>(bytes.size() / 4, bytes.size() - 1)(rng);
      check_file(bytes.substr(0, cut), fmt::format("{} cut at {}", name, cut));
      std::string bad = bytes;
      for (int f = 0; f < 40; ++f) {
        const std::size_t at = std::uniform_int_distribution<std::size_t>(0, bad.size() - 1)(rng);
        bad[at] = static_cast<char>(rng());
      }
      check_file(bad, fmt::format("{} with 40 bytes changed (draw {})", name, k));
    }
  }
}

// read_file maps a file larger than its first 8 MiB chunk and hands the rest over in place.
TEST(ReadFileMapped, LargeFilesGiveTheSameCallbacksAsTheirBytes) {
  for (const auto& [args, name, reader] : {std::tuple<std::string, std::string, std::string>{"--ulog-mb 19.5", "mapped.ulg", "ulog"},
                                           {"--rows 260000", "mapped.csv", "csv"}}) {
    const std::string bytes = simulated(args, name);
    ASSERT_GT(bytes.size(), 17u << 20) << args;  // three chunks, the last a partial one
    CallLog log;
    auto r = read_file(registry(), (fs::path(IMUCAL_TEST_TMP) / name).string(), log, ReaderOptions{});
    ASSERT_TRUE(r) << r.error().message;
    std::vector<std::string> want = {"format " + reader};
    const auto fed = calls(bytes, true, 8u << 20, reader);
    want.insert(want.end(), fed.begin(), fed.end());
    expect_same(want, log.lines, name + " through read_file");
  }
}

}  // namespace
}  // namespace imucal
