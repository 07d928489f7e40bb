#include "compute_bench.hpp"

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "step_rig.hpp"

namespace aslpd::timing {
namespace {

void run_steps(benchmark::State& st, bool feedforward) {
  // The rig aslpd_bench times too (tools/bench/step_rig.hpp).
  bench::StepRig rig(static_cast<int>(st.range(0)), feedforward, 1e-3);
  for (auto _ : st) {
    const Code c = rig.next();
    benchmark::DoNotOptimize(c);
    benchmark::DoNotOptimize(rig.out().torque_Nm.data());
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
