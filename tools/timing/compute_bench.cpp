#include "compute_bench.hpp"

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "aslpd/controller.hpp"

namespace aslpd::timing {
namespace {

constexpr std::size_t kTicks = 4096;

// A controller with one committed iteration, so the ASL-PD step really reads
// a stored profile; the state is off the reference so every term is live.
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
    c.period_s = 1e-3;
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
    if (!ok(ctl.begin_iteration(0, kTicks))) std::abort();
    for (std::size_t k = 0; k < kTicks; ++k) step(static_cast<Tick>(k));
    if (!ok(ctl.end_iteration())) std::abort();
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
      // Iteration boundary: O(1) commit + begin, once per 4096 steps.
      (void)rig.ctl.end_iteration();
      (void)rig.ctl.begin_iteration(1, kTicks);
      k = 0;
    }
    const Code c = rig.step(k++);
    benchmark::DoNotOptimize(c);
    benchmark::DoNotOptimize(rig.out.torque_Nm.data());
  }
}

// Keeps each repetition's real time per step; Google Benchmark's console
// output stays off so the tool prints one table.
class Collector final : public benchmark::BenchmarkReporter {
 public:
  bool ReportContext(const Context&) override { return true; }
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      if (r.run_type != Run::RT_Iteration || r.error_occurred) continue;
      // Time unit is ns (the default); adjusted = per iteration.
      times[r.run_name.function_name + "/" + r.run_name.args].push_back(r.GetAdjustedRealTime());
    }
  }
  std::map<std::string, std::vector<double>> times;
};

}  // namespace

std::vector<ComputeRow> run_compute_benchmarks(const ComputeOptions& opt) {
  char arg0[] = "aslpd_timing";
  char* argv[] = {arg0, nullptr};
  int argc = 1;
  benchmark::Initialize(&argc, argv);
  for (const bool ff : {true, false}) {
    auto* b = benchmark::RegisterBenchmark(ff ? "aslpd_step" : "plain_pd_step",
                                           [ff](benchmark::State& st) { run_steps(st, ff); });
    b->Arg(2)->Arg(6)->Arg(12)->Repetitions(opt.repetitions)->MinTime(opt.min_time_s);
  }
  Collector collector;
  benchmark::RunSpecifiedBenchmarks(&collector);
  benchmark::ClearRegisteredBenchmarks();

  std::vector<ComputeRow> rows;
  for (const bool ff : {true, false}) {
    for (const int n : {2, 6, 12}) {
      const auto it = collector.times.find(std::string(ff ? "aslpd_step" : "plain_pd_step") + "/" +
                                           std::to_string(n));
      if (it == collector.times.end()) continue;
      const Spread s = spread_of(it->second);
      rows.push_back(ComputeRow{ff ? "ASL-PD" : "plain PD", n, s.n, s.median, s.min, s.max});
    }
  }
  return rows;
}

}  // namespace aslpd::timing
