// Hold detection over one hour at 1 kHz (3.6 M accel + 3.6 M gyro samples) of a person's
// session (imucal-sim's hand profile: poses, then a long tumble), batch and live (0.25 s
// updates). Figures, not asserts: run build/bench/imucal_bench_detect.
#include <benchmark/benchmark.h>

#include "hand_motion.hpp"
#include "imucal/imucal.hpp"

namespace {

using namespace imucal;

struct Hour {
  std::vector<Sample> acc, gyr;
  std::size_t holds = 0;
};

const Hour& hour() {
  static const Hour h = [] {
    sim::HandOptions o;
    o.rate_hz = 1000;
    o.tumble_s = 3600 - 100;
    const auto rec = sim::simulate_hand_recording(sim::example_truth(), sim::sphere_directions(30), o);
    Hour out;
    for (const Sample& s : rec.samples) {
      if (s.id.kind == SensorKind::kAccel) out.acc.push_back(s);
      if (s.id.kind == SensorKind::kGyro) out.gyr.push_back(s);
    }
    out.holds = rec.holds.size();
    return out;
  }();
  return h;
}

void BM_DetectHour(benchmark::State& state) {
  const Hour& h = hour();
  std::size_t found = 0;
  for (auto _ : state) {
    const StaticDetection d = detect_static(h.acc, h.gyr);
    found = d.intervals.size();
    benchmark::DoNotOptimize(found);
  }
  state.counters["samples"] = static_cast<double>(h.acc.size());
  state.counters["holds_true"] = static_cast<double>(h.holds);
  state.counters["holds_found"] = static_cast<double>(found);
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(h.acc.size()));
}

void BM_TrackHourLive(benchmark::State& state) {
  const Hour& h = hour();
  for (auto _ : state) {
    HoldTracker t;
    std::size_t na = 0;
    while (na < h.acc.size()) {
      na = std::min(h.acc.size(), na + 250);
      t.update(std::span(h.acc).first(na), std::span(h.gyr).first(na));
    }
    benchmark::DoNotOptimize(t.detection().intervals.size());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(h.acc.size()));
}

}  // namespace

BENCHMARK(BM_DetectHour)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_TrackHourLive)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_MAIN();
