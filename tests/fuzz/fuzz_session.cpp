// libFuzzer target: a live Session fed arbitrary bytes as if a vehicle sent them, in chunks
// whose sizes and time steps the input chooses, polled in between, then snapshotted and
// finished. Any crash, hang or sanitizer report is a finding.
#include <cstddef>
#include <cstdint>
#include <span>

#include "fuzz_support.hpp"
#include "imucal/imucal.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const imucal::Registry reg = imucal::Registry::with_builtins();
  imucal::SessionOptions o;
  o.talk = size > 0 && (data[0] & 1);
  o.accel.solver_options.max_iterations = imucal::fuzz::kMaxIterations;
  o.mag.solver_options.max_iterations = imucal::fuzz::kMaxIterations;
  imucal::Session s(reg, o);
  std::int64_t now = 1'000'000;
  std::size_t i = size > 0 ? 1 : 0;
  while (i < size) {
    const std::size_t chunk = 1 + data[i] % 96;
    now += static_cast<std::int64_t>(data[i]) * 997;  // up to ~0.25 s per step
    ++i;
    const std::size_t n = std::min(chunk, size - i);
    s.feed(std::span<const std::uint8_t>(data + i, n), now);
    (void)s.poll(now);
    i += n;
  }
  (void)s.snapshot();
  (void)imucal::snapshot_to_json(s.snapshot());
  if (size > 0 && (data[0] & 2)) (void)s.finish();  // the full fit is slow: on half of the inputs
  return 0;
}
