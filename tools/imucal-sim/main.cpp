// imucal-sim: writes a synthetic recording with known calibration errors as imucal CSV.
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <cstdio>
#include <cstring>
#include <optional>
#include <random>

#include "simulate.hpp"
#include "tlog_out.hpp"

using namespace imucal;

namespace {

// A plain ULog writer for benchmarks: the formats PX4 writes for the three sensor topics.
int write_ulog(const std::string& path, double mb, unsigned seed) {
  std::string s("\x55\x4c\x6f\x67\x01\x12\x35\x01", 8);
  auto put64 = [&](std::uint64_t v) { s.append(reinterpret_cast<const char*>(&v), 8); };
  auto msg = [&](char type, const std::string& p) {
    const std::uint16_t n = static_cast<std::uint16_t>(p.size());
    s.append(reinterpret_cast<const char*>(&n), 2);
    s.push_back(type);
    s += p;
  };
  put64(0);
  msg('B', std::string(40, '\0'));
  const char* topics[3] = {"sensor_accel", "sensor_gyro", "sensor_mag"};
  for (const char* t : topics) {
    msg('F', std::string(t) + ":uint64_t timestamp;uint64_t timestamp_sample;uint32_t device_id;float x;float y;float z;"
                              "float temperature;uint32_t error_count;uint8_t[7] _padding0");
  }
  for (int i = 0; i < 3; ++i) {
    std::string a(1, '\0');
    const std::uint16_t id = static_cast<std::uint16_t>(i);
    a.append(reinterpret_cast<const char*>(&id), 2);
    a += topics[i];
    msg('A', a);
  }
  std::mt19937 rng(seed);
  std::normal_distribution<float> n(0, 0.02f);
  const std::size_t target = static_cast<std::size_t>(mb * 1e6);
  s.reserve(target + 1024);
  std::uint64_t t = 1000000;
  while (s.size() < target) {
    for (std::uint16_t i = 0; i < 3; ++i) {
      std::string d(2 + 8 + 8 + 4 + 4 * 5, '\0');
      std::memcpy(&d[0], &i, 2);
      std::memcpy(&d[2], &t, 8);
      std::memcpy(&d[10], &t, 8);
      const std::uint32_t dev = 1000u + i;
      std::memcpy(&d[18], &dev, 4);
      const float v[5] = {n(rng), n(rng), (i == 0 ? -9.8f : 0.4f) + n(rng), 40.0f, 0.0f};
      std::memcpy(&d[22], v, sizeof v);
      msg('D', d);
    }
    t += 1000;
  }
  if (auto w = write_file_atomic(path, s); !w) {
    std::fprintf(stderr, "imucal-sim: %s\n", w.error().message.c_str());
    return 1;
  }
  std::fprintf(stderr, "imucal-sim: wrote %.0f MB of ULog to %s\n", static_cast<double>(s.size()) / 1e6, path.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"imucal-sim: synthetic IMU recording (poses + tumble) with known truth, as CSV"};
  std::string out, truth_out;
  int poses = 10;
  double rows = 0, tumble_s = 60, rate = 100, accel_noise = 0.02, mag_noise = 0.002;
  unsigned seed = 1;
  app.add_option("-o,--out", out, "CSV file to write")->required();
  app.add_option("--poses", poses, "still poses: 10 = the course's, other n = spread over the sphere");
  app.add_option("--tumble", tumble_s, "tumble duration after the poses, s");
  app.add_option("--rows", rows, "make the recording this many rows long (extends the tumble)");
  app.add_option("--rate", rate, "sample rate, Hz");
  app.add_option("--accel-noise", accel_noise, "accelerometer noise, m/s^2 per axis");
  app.add_option("--mag-noise", mag_noise, "magnetometer noise, gauss per axis");
  app.add_option("--seed", seed, "random seed");
  app.add_option("--truth", truth_out, "write the true calibration as JSON here");
  double ulog_mb = 0;
  bool tlog = false;
  std::optional<double> lat, lon;
  double alt_m = 0;
  app.add_flag("--tlog", tlog, "instead of CSV, write a PX4-style MAVLink tlog (SCALED_IMU, parameters, GPS) as imucal-tui records");
  app.add_option("--lat", lat, "--tlog: also stream GPS_RAW_INT at this latitude, degrees (the WMM then sets the field)");
  app.add_option("--lon", lon, "--tlog: GPS longitude, degrees");
  app.add_option("--ulog-mb", ulog_mb, "instead of CSV, write a PX4 ULog of about this many MB (sensor_accel/gyro/mag at 1 kHz)");
  CLI11_PARSE(app, argc, argv);
  if (ulog_mb > 0) return write_ulog(out, ulog_mb, seed);
  sim::RecordingOptions o;
  o.rate_hz = rate;
  o.tumble_s = tumble_s;
  o.accel_noise = accel_noise;
  o.mag_noise = mag_noise;
  o.seed = seed;
  const auto dirs = poses == 10 ? sim::course_directions() : sim::sphere_directions(poses);
  if (rows > 0) {
    const double pose_s = poses * o.hold_s + (poses - 1) * o.move_s;
    o.tumble_s = std::max(0.0, rows / rate - pose_s);
  }
  const sim::Truth truth = sim::example_truth();
  const std::vector<Sample> s = sim::simulate_recording(truth, dirs, o);
  if (!truth_out.empty()) {
    auto aff = [](const Affine& a) {
      return fmt::format("{{\"M\": [[{},{},{}],[{},{},{}],[{},{},{}]], \"b\": [{},{},{}]}}", a.M(0, 0), a.M(0, 1),
                         a.M(0, 2), a.M(1, 0), a.M(1, 1), a.M(1, 2), a.M(2, 0), a.M(2, 1), a.M(2, 2), a.b(0), a.b(1),
                         a.b(2));
    };
    const std::string j = fmt::format("{{\"accel\": {}, \"mag\": {}, \"field_gauss\": {}}}\n", aff(truth.accel),
                                      aff(truth.mag), o.field_world_gauss.norm());
    if (auto w = write_file_atomic(truth_out, j); !w) {
      std::fprintf(stderr, "imucal-sim: %s\n", w.error().message.c_str());
      return 1;
    }
  }
  const std::size_t n = s.size() / 3;
  if (tlog) {
    if (auto w = write_file_atomic(out, sim::tlog_of(s, lat && lon ? std::optional<std::array<double, 3>>(std::array<double, 3>{*lat, *lon, alt_m}) : std::nullopt)); !w) {
      std::fprintf(stderr, "imucal-sim: %s\n", w.error().message.c_str());
      return 1;
    }
    std::fprintf(stderr, "imucal-sim: wrote %zu SCALED_IMU frames to %s\n", n, out.c_str());
    return 0;
  }
  std::string text = "t,ax,ay,az,gx,gy,gz,mx,my,mz\n";
  text.reserve(n * 100);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 &a = s[i].value, &g = s[n + i].value, &m = s[2 * n + i].value;
    fmt::format_to(std::back_inserter(text), "{:.6f},{:.7g},{:.7g},{:.7g},{:.7g},{:.7g},{:.7g},{:.7g},{:.7g},{:.7g}\n",
                   static_cast<double>(s[i].t_us) * 1e-6, a.x(), a.y(), a.z(), g.x(), g.y(), g.z(), m.x(), m.y(), m.z());
  }
  if (auto w = write_file_atomic(out, text); !w) {
    std::fprintf(stderr, "imucal-sim: %s\n", w.error().message.c_str());
    return 1;
  }
  std::fprintf(stderr, "imucal-sim: wrote %zu rows to %s\n", n, out.c_str());
  return 0;
}
