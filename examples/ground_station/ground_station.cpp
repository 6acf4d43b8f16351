// A minimal "ground station" host for imucal::Session: it feeds the bytes of a recorded tlog
// (8-byte big-endian µs timestamp + one MAVLink frame, the format QGroundControl and
// imucal-tui record) as if they came from the vehicle, prints a snapshot line every second of
// log time, and at the end prints the result and the firmware's parameter file.
//
//   ground_station RECORDING.tlog
//
// A real ground station does the same with the bytes of the link it already has, calls
// poll() from its event loop, and sends what poll() returns.
#include <imucal/imucal.hpp>
#include <imucal/session.hpp>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <vector>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: ground_station RECORDING.tlog\n");
    return 2;
  }
  std::ifstream f(argv[1], std::ios::binary);
  const std::vector<std::uint8_t> log((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (!f.eof() && log.empty()) {
    std::fprintf(stderr, "ground_station: cannot read %s\n", argv[1]);
    return 1;
  }
  const imucal::Registry registry = imucal::Registry::with_builtins();
  imucal::SessionOptions options;
  options.talk = false;  // a recording: nobody to send heartbeats or requests to
  imucal::Session session(registry, options);

  std::int64_t next_print_us = 0;
  std::size_t pos = 0;
  while (pos + 10 <= log.size()) {
    std::int64_t t_us = 0;
    for (int k = 0; k < 8; ++k) t_us = (t_us << 8) | log[pos + static_cast<std::size_t>(k)];
    const std::uint8_t stx = log[pos + 8], len = log[pos + 9];
    std::size_t frame = 1;  // not a start byte: skip it, the session's parser resynchronises
    if (stx == 0xFD) frame = 12 + len + ((pos + 10 < log.size() && (log[pos + 10] & 1)) ? 13 : 0);
    if (stx == 0xFE) frame = 8 + len;
    frame = std::min(frame, log.size() - pos - 8);
    session.feed(std::span<const std::uint8_t>(log.data() + pos + 8, frame), t_us);
    (void)session.poll(t_us);  // bytes to send: none while replaying
    pos += 8 + frame;
    if (t_us >= next_print_us) {
      const imucal::SessionSnapshot s = session.snapshot();
      std::size_t poses = 0;
      for (const auto& p : s.poses) poses += p.done ? 1 : 0;
      std::printf("[%s] poses %zu/10, points %zu, mag gaps %.1f %%, accel rms %.4g -> %.4g, mag rms %.4g -> %.4g | %s\n",
                  std::string(imucal::to_string(s.phase)).c_str(), poses, s.accel_points, s.mag_gaps_pct,
                  s.accel_fit.before.rms, s.accel_fit.after.rms, s.mag_fit.before.rms, s.mag_fit.after.rms,
                  s.instruction.c_str());
      next_print_us = t_us + 1000000;
    }
  }
  const imucal::InputResult result = session.finish();
  for (const imucal::SensorResult& r : result.calibrations) std::printf("%s", r.brief().c_str());
  for (const imucal::SensorFailure& e : result.failures) std::printf("FAILED: %s\n", e.error.message.c_str());
  auto px4 = registry.exporter("px4");
  if (px4 && !result.calibrations.empty()) {
    if (auto text = (*px4)->render(result, {})) std::printf("%s", text->c_str());
  }
  return result.failures.empty() && !result.calibrations.empty() ? 0 : 1;
}
