// Solver benchmarks: accelerometer solve on 10 and 40 feature points, magnetometer fit on
// 1e4, 1e5 and 1e6 samples, per solver. Figures, not asserts: run build/bench/imucal_bench.
#include <benchmark/benchmark.h>

#include <random>

#include "imucal/imucal.hpp"
#include "simulate.hpp"

namespace {

using namespace imucal;

const Registry& registry() {
  static const Registry r = Registry::with_builtins();
  return r;
}

void BM_AccelSolve(benchmark::State& state, const std::string& solver, const std::string& model) {
  std::mt19937_64 rng(1);
  const int n = static_cast<int>(state.range(0));
  const auto dirs = n == 10 ? sim::course_directions() : sim::sphere_directions(n);
  const auto pts = sim::simulate_feature_points(sim::example_truth().accel, dirs, 9.80665, 0.02, 300, rng);
  AccelTaskOptions o;
  o.solver = solver;
  o.model = model;
  for (auto _ : state) {
    auto r = calibrate_accel_points(registry(), pts, o);
    if (!r) state.SkipWithError(r.error().message.c_str());
    benchmark::DoNotOptimize(r);
  }
  state.SetItemsProcessed(state.iterations() * n);
}

void BM_MagFit(benchmark::State& state, const std::string& solver) {
  std::mt19937_64 rng(2);
  const auto v = sim::simulate_mag_sphere(sim::example_truth().mag, static_cast<std::size_t>(state.range(0)), 0.5,
                                          0.003, rng);
  MagTaskOptions o;
  o.solver = solver;
  o.field_gauss = 0.5;
  o.solver_options.threads = 2;
  for (auto _ : state) {
    auto r = calibrate_mag_vectors(registry(), v, o);
    if (!r) state.SkipWithError(r.error().message.c_str());
    benchmark::DoNotOptimize(r);
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}

BENCHMARK_CAPTURE(BM_AccelSolve, ceres_lm_diag_k, "ceres_lm", "diag_k")->Arg(10)->Arg(40)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_AccelSolve, ceres_lm_misalign, "ceres_lm", "misalign")->Arg(40)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_AccelSolve, course_lm_diag_k, "course_lm", "diag_k")->Arg(10)->Arg(40)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_AccelSolve, ellipsoid_lsq_diag_k, "ellipsoid_lsq", "diag_k")->Arg(10)->Arg(40)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_MagFit, ceres_lm, "ceres_lm")->Arg(10000)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_MagFit, ellipsoid_lsq, "ellipsoid_lsq")->Arg(10000)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_MagFit, course_lm, "course_lm")->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
