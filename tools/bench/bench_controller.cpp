// Compute benchmarks (Google Benchmark). Quote medians and ratios measured side
// by side in one run: `aslpd_bench --benchmark_repetitions=10
// --benchmark_report_aggregates_only=true`.
//  - ASL-PD step vs plain PD step (same guards and limits, store switched off)
//    for N = 2 and N = 6 (and 12): the feedforward store's cost.
//  - The whole 9-iteration serial reproduction in-process.
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "aslpd/controller.hpp"
#include "aslpd/q_filter.hpp"
#include "serial_study.hpp"

namespace {

using namespace aslpd;

constexpr std::size_t kTicks = 4096;  // a power of two: the tick index wraps cheaply

struct StepRig {
  std::vector<double> mem;
  AslPdController ctl;
  ReferenceSample ref;
  hal::JointState state;
  StepOutput out;

  StepRig(int n, bool feedforward) {
    ControllerConfig c{};
    c.joints = n;
    c.kp0.setConstant(n, 20.0);
    c.kd0.setConstant(n, 10.0);
    c.period_s = 2.5e-4;
    c.feedforward_enabled = feedforward;
    for (int i = 0; i < n; ++i) {
      c.limits[i].max_torque_Nm = 500.0;
      c.limits[i].max_slew_Nm_per_s = 1e6;
      c.limits[i].max_abs_error_rad = 3.0;
      c.limits[i].max_abs_velocity_rad_s = 50.0;
    }
    mem.assign(FeedforwardStore::required_doubles(kTicks, n, 2), 0.0);
    if (!ok(ctl.configure(c, mem, kTicks))) std::abort();
    ref.q_rad.setConstant(n, 0.3);
    ref.qdot_rad_s.setConstant(n, 0.1);
    ref.qddot_rad_s2.setZero(n);
    state.q_rad.setConstant(n, 0.29);
    state.qdot_rad_s.setConstant(n, 0.05);
    // Commit one iteration so the ASL-PD step really reads a stored profile.
    begin();
    for (std::size_t k = 0; k < kTicks; ++k) step(static_cast<Tick>(k));
    if (!ok(ctl.end_iteration())) std::abort();
    begin();
  }
  void begin() {
    if (!ok(ctl.begin_iteration(1, kTicks))) std::abort();
  }
  Code step(Tick k) {
    state.sample_tick = k;
    return ctl.step(k, ref, state, out);
  }
};

void run_steps(benchmark::State& st, bool feedforward) {
  const int n = static_cast<int>(st.range(0));
  StepRig rig(n, feedforward);
  Tick k = 0;
  for (auto _ : st) {
    if (k == static_cast<Tick>(kTicks)) {
      // Iteration boundary outside the timed region's hot path cost model:
      // commit + begin are O(1), included here once per 4096 steps.
      if (feedforward && !ok(rig.ctl.end_iteration())) std::abort();
      if (!feedforward) (void)rig.ctl.end_iteration();
      rig.begin();
      k = 0;
    }
    const Code c = rig.step(k++);
    benchmark::DoNotOptimize(c);
    benchmark::DoNotOptimize(rig.out.torque_Nm.data());
  }
  st.SetItemsProcessed(st.iterations());
}

void BM_AslPdStep(benchmark::State& st) { run_steps(st, true); }
void BM_PlainPdStep(benchmark::State& st) { run_steps(st, false); }
BENCHMARK(BM_AslPdStep)->Arg(2)->Arg(6)->Arg(12);
BENCHMARK(BM_PlainPdStep)->Arg(2)->Arg(6)->Arg(12);

// The Q-filter pass that runs between iterations: 5 s at 1 kHz, every joint,
// order 2 (one biquad) forward and backward.
void BM_QFilterBetweenIterations(benchmark::State& st) {
  const int n = static_cast<int>(st.range(0));
  constexpr std::size_t kProfileTicks = 5000;
  std::vector<double> profile(kProfileTicks * static_cast<std::size_t>(n));
  for (std::size_t i = 0; i < profile.size(); ++i) profile[i] = std::sin(0.001 * static_cast<double>(i));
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
