// The DataFlash reader's fast path (boundaries found in one pass, messages decoded on two threads,
// emitted in order) against its plain path (one thread, small odd-sized chunks): every callback,
// in order, with its values to the bit, on the real logs, simulated flights and warm-ups, and on
// corrupted and truncated copies of them. The plain path is what the reader did before the fast
// path existed (traces of the old build were compared once; see the commit).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include "flight_log.hpp"
#include "imucal/gps_time.hpp"
#include "imucal/imucal.hpp"
#include "simulate.hpp"
#include "support/test_util.hpp"
#include "warmup_logs.hpp"

namespace imucal {
namespace {

// Every callback as a line; doubles in hex (%a) so that equal text is equal bits.
class TraceSink final : public SampleSink {
 public:
  std::string text;
  std::size_t lines = 0;
  void on_format(std::string_view f) override { line("format %.*s", sv(f), f.data()); }
  void on_sample(const Sample& s) override {
    line("sample %lld %d/%d %a %a %a", ll(s.t_us), kind(s.id), s.id.instance, s.value.x(), s.value.y(), s.value.z());
  }
  void on_size_hint(std::size_t n) override { line("hint %zu", n); }
  void on_stream(const StreamInfo& i) override {
    line("stream %d/%d %s %d %u %d", kind(i.id), i.id.instance, i.source.c_str(), i.source_instance, i.device_id, int(i.calibrated));
  }
  void on_fix(const GeoFix& f) override {
    line("fix %lld %a %a %a %d %s %lld", ll(f.t_us), f.lat_deg, f.lon_deg, f.alt_m, f.fix_type, f.source.c_str(), ll(f.utc_us));
  }
  void on_temperature(const TemperatureReading& r) override { line("temp %lld %d/%d %a", ll(r.t_us), kind(r.id), r.id.instance, r.temp_degc); }
  void on_baro(const BaroReading& r) override {
    line("baro %lld %d %u %a %a", ll(r.t_us), r.instance, r.device_id, r.pressure_pa, r.temp_degc);
  }
  void on_attitude(const AttitudeSample& a) override {
    const auto& q = a.body_to_ned;
    line("att %lld %a %a %a %a %.*s", ll(a.t_us), q.w(), q.x(), q.y(), q.z(), sv(a.source), a.source.data());
  }
  void on_current(const CurrentSample& c) override { line("curr %lld %a", ll(c.t_us), c.current_a); }
  void on_throttle(const ThrottleSample& t) override { line("thr %lld %a", ll(t.t_us), t.throttle); }
  void on_info(std::string_view k, std::string_view v) override { line("info %.*s=%.*s", sv(k), k.data(), sv(v), v.data()); }
  void on_param(std::string_view n, double v) override { line("param %.*s %a", sv(n), n.data(), v); }
  void on_error(std::string_view m, bool rec) override { line("error %d %.*s", int(rec), sv(m), m.data()); }

 private:
  static int sv(std::string_view s) { return static_cast<int>(s.size()); }
  static long long ll(std::int64_t v) { return static_cast<long long>(v); }
  static int kind(SensorId id) { return static_cast<int>(id.kind); }
  template <class... A>
  void line(const char* f, A... a) {
    char buf[512];
    std::snprintf(buf, sizeof buf, f, a...);
    text += buf;
    text += '\n';
    ++lines;
  }
};

std::span<const std::byte> bytes(const std::string& s) { return {reinterpret_cast<const std::byte*>(s.data()), s.size()}; }

// The reader fed `data` in chunks of `chunk` bytes (cycling through a few odd sizes when
// `odd`), with `threads` threads.
std::string trace(const std::string& data, std::size_t chunk, unsigned threads, bool odd = false) {
  const Registry reg = Registry::with_builtins();
  TraceSink sink;
  ReaderOptions o;
  o.threads = threads;
  o.input_bytes = data.size();
  auto r = (*reg.reader("dataflash"))->create(sink, o);
  const auto all = bytes(data);
  const std::size_t sizes[] = {chunk, 1, 2, 3, 88, 89, 90, 4093};
  std::size_t k = 0;
  for (std::size_t i = 0; i < all.size();) {
    const std::size_t n = std::min(odd ? sizes[k++ % 8] : chunk, all.size() - i);
    r->feed(all.subspan(i, n));
    i += n;
  }
  r->finish();
  return sink.text;
}

std::string read_file_text(const std::string& p) { return test::read_text(p); }

struct Case {
  std::string name, data;
};

std::string sim_flight(const std::vector<std::string>& att, int compasses, const std::string& interference, const std::string& throttle_log) {
  sim::FlightSpec s;
  s.duration_s = 120;
  s.attitude_messages = att;
  s.compasses = compasses;
  s.interference = interference;
  s.throttle_log = throttle_log;
  s.seed = 7;
  return sim::flight_dataflash(sim::simulate_flight(s), sim::FlightPlace{});
}

std::string sim_warmup() {
  sim::WarmupOptions o;
  o.seed = 3;
  o.duration_s = 60;
  o.rate_hz = 50;
  const sim::WarmupRecording w = sim::simulate_warmup(o, sim::example_truth().accel);
  sim::ArduPilotWarmupState fw;
  fw.tcal = sim::example_active_tcal(w);
  return sim::warmup_dataflash(w, fw);
}

// Damaged copies: bytes flipped here and there, a run of garbage, a dropped stretch, a cut
// inside a message, a FMT's header broken.
std::vector<Case> damaged(const Case& c) {
  std::vector<Case> out;
  std::mt19937 rng(42);
  std::string d = c.data;
  for (int i = 0; i < 40; ++i) d[rng() % d.size()] = static_cast<char>(rng());
  out.push_back({c.name + " flipped", d});
  d = c.data;
  d.insert(d.size() / 3, std::string(1000, '\xA3'));
  d.insert(d.size() / 2, "\xA3\x95\x80garbage\xA3\x95");
  out.push_back({c.name + " garbage", d});
  d = c.data;
  d.erase(d.size() / 4, 12345);
  out.push_back({c.name + " gap", d});
  out.push_back({c.name + " cut", c.data.substr(0, c.data.size() * 2 / 3 + 17)});
  d = c.data;
  if (d.size() > 400) d[200] = 0, d[289] = 0x11;  // likely inside the FMT block
  out.push_back({c.name + " fmt", d});
  out.push_back({c.name + " head", c.data.substr(0, 500)});
  return out;
}

std::vector<Case> cases() {
  std::vector<Case> base;
  if (test::shared_data_present())
    for (const char* f : {"apm_copter_log171.bin", "apm_truncated_80k.bin", "ardusub_small.bin"}) {
      const std::string p = std::string(IMUCAL_SHARED_DATA) + "/logs/dataflash/" + f;
      if (std::filesystem::exists(p)) base.push_back({f, read_file_text(p)});
    }
  base.push_back({"flight ATT", sim_flight({"ATT"}, 1, "current", "")});
  base.push_back({"flight all attitudes", sim_flight({"XKQ", "ATT", "AHR2", "XKF1", "NKF1", "NKQ"}, 2, "current", "")});
  base.push_back({"flight RCOU", sim_flight({"ATT"}, 1, "throttle", "RCOU")});
  base.push_back({"flight CTUN", sim_flight({"AHR2"}, 3, "throttle", "")});
  base.push_back({"warmup", sim_warmup()});
  std::vector<Case> all = base;
  for (const Case& c : base)
    for (Case& d : damaged(c)) all.push_back(std::move(d));
  return all;
}

TEST(DataflashParallel, EveryCallbackAsThePlainPath) {
  for (const Case& c : cases()) {
    SCOPED_TRACE(c.name);
    const std::string plain = trace(c.data, 7, 1, true);
    ASSERT_GT(plain.size(), 0u);
    for (unsigned threads : {1u, 2u, 3u})
      for (std::size_t chunk : {c.data.size(), std::size_t{1} << 20, std::size_t{300001}}) {
        const std::string fast = trace(c.data, chunk, threads);
        if (fast == plain) continue;
        std::size_t at = 0;
        while (at < fast.size() && at < plain.size() && fast[at] == plain[at]) ++at;
        const std::size_t from = plain.rfind('\n', at) == std::string::npos ? 0 : plain.rfind('\n', at) + 1;
        ADD_FAILURE() << c.name << " threads " << threads << " chunk " << chunk << ": first difference at\n  plain: "
                      << plain.substr(from, 160) << "\n  fast:  " << fast.substr(from, 160);
        break;
      }
  }
}

// Independent checks of what the trace holds: the simulated flight's message counts (its writer
// says how many it wrote), so equal traces are not equal nonsense.
TEST(DataflashParallel, SimulatedFlightCounts) {
  sim::FlightSpec s;
  s.duration_s = 120;
  s.seed = 7;
  const sim::FlightRecording rec = sim::simulate_flight(s);
  const std::string t = trace(sim::flight_dataflash(rec, sim::FlightPlace{}), 1 << 20, 2);
  auto count = [&](const std::string& head) {
    std::size_t n = 0;
    for (std::size_t p = 0; (p = t.find("\n" + head, p)) != std::string::npos; ++p) ++n;
    return n;
  };
  EXPECT_EQ(count("sample "), rec.mag.size());
  // The writer stops with the last MAG: later attitudes are not in the log.
  std::size_t att = 0;
  for (const AttitudeSample& a : rec.attitude) att += a.t_us <= rec.mag.back().t_us ? 1 : 0;
  EXPECT_EQ(count("att "), att);
}

// With IMUCAL_DF_TRACE_DIR set, writes the plain path's trace of each case there (to compare two
// builds of the reader with cmp).
TEST(DataflashParallel, DumpTraces) {
  const char* dir = std::getenv("IMUCAL_DF_TRACE_DIR");
  if (dir == nullptr) GTEST_SKIP() << "IMUCAL_DF_TRACE_DIR not set";
  int i = 0;
  for (const Case& c : cases()) test::write_text(std::string(dir) + "/" + std::to_string(i++) + ".txt", c.name + "\n" + trace(c.data, 7, 1, true));
  if (const char* big = std::getenv("IMUCAL_DF_TRACE_BIG")) test::write_text(std::string(dir) + "/big.txt", trace(read_file_text(big), 1 << 23, 1));
}

}  // namespace
}  // namespace imucal
