// Compute benchmarks (Google Benchmark). Quote medians and ratios measured side
// by side in one run: `aslpd_bench --benchmark_repetitions=10
// --benchmark_report_aggregates_only=true`.
//  - ASL-PD step vs plain PD step (same guards and limits, store switched off)
//    for N = 2 and N = 6 (and 12): the feedforward store's cost.
//  - The whole 9-iteration serial reproduction in-process.
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "aslpd/q_filter.hpp"
#include "serial_study.hpp"
#include "step_rig.hpp"

namespace {

using namespace aslpd;

void run_steps(benchmark::State& st, bool feedforward) {
  // The shared rig (step_rig.hpp): the same step aslpd_timing's compute suite times.
  bench::StepRig rig(static_cast<int>(st.range(0)), feedforward, 2.5e-4);
  for (auto _ : st) {
    const Code c = rig.next();
    benchmark::DoNotOptimize(c);
    benchmark::DoNotOptimize(rig.out().torque_Nm.data());
  }
  st.SetItemsProcessed(st.iterations());
}

void BM_AslPdStep(benchmark::State& st) {
  run_steps(st, true);
}
void BM_PlainPdStep(benchmark::State& st) {
  run_steps(st, false);
}
BENCHMARK(BM_AslPdStep)->Arg(2)->Arg(6)->Arg(12);
BENCHMARK(BM_PlainPdStep)->Arg(2)->Arg(6)->Arg(12);

// The Q-filter pass that runs between iterations: 5 s at 1 kHz, every joint,
// order 2 (one biquad) forward and backward.
void BM_QFilterBetweenIterations(benchmark::State& st) {
  const int n = static_cast<int>(st.range(0));
  constexpr std::size_t kProfileTicks = 5000;
  std::vector<double> profile(kProfileTicks * static_cast<std::size_t>(n));
  for (std::size_t i = 0; i < profile.size(); ++i)
    profile[i] = std::sin(0.001 * static_cast<double>(i));
  std::vector<double> scratch(QFilter::required_scratch(kProfileTicks));
  QFilter f;
  if (!ok(f.configure({20.0, 2}, 1000.0, scratch, kProfileTicks))) std::abort();
  for (auto _ : st) {
    for (int j = 0; j < n; ++j) f.apply(profile, kProfileTicks, n, j);
    benchmark::DoNotOptimize(profile.data());
  }
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(profile.size()));
}
BENCHMARK(BM_QFilterBetweenIterations)->Arg(2)->Arg(6)->Unit(benchmark::kMicrosecond);

void BM_SerialReproduction9Iterations(benchmark::State& st) {
  for (auto _ : st) {
    st.PauseTiming();
    tools::SerialStudy study;
    tools::SerialStudyConfig cfg{};
    cfg.trace_iterations.clear();
    if (!study.configure(cfg).empty()) std::abort();
    st.ResumeTiming();
    double last = 0.0;
    for (int j = 0; j < cfg.iterations; ++j) {
      const IterationReport r = study.run_iteration(j);
      if (!ok(r.result)) std::abort();
      last = r.metrics.max_abs_e_rad[0];
    }
    benchmark::DoNotOptimize(last);
  }
}
BENCHMARK(BM_SerialReproduction9Iterations)->Unit(benchmark::kMillisecond)->Iterations(5);

}  // namespace

BENCHMARK_MAIN();
