// The timing tool's results: every figure of one invocation, printed as a
// table, written as JSON, and plotted (gnuplot, when installed).
// A new suite (the CAN path: lockstep over vcan, CiA 402 cycle) adds its rows
// here and a SuiteStatus entry; suites that cannot run say why in the output.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "aslpd/hal/rt_setup.hpp"
#include "aslpd/telemetry.hpp"

namespace aslpd::timing {

// Percentiles of one latency histogram, ns (1 us bins: floored to the us).
struct LatencySummary {
  std::uint64_t count = 0;
  std::uint64_t overflow = 0;
  std::int64_t min_ns = 0;
  std::int64_t p50_ns = 0;
  std::int64_t p99_ns = 0;
  std::int64_t p999_ns = 0;
  std::int64_t max_ns = 0;
  double mean_ns = 0.0;
};
LatencySummary summarize(const telemetry::LatencyHistogram& h);

// The three percentiles and the max, in one order everywhere (table, JSON, ratios).
inline constexpr int kStats = 4;
inline constexpr const char* kStatNames[kStats] = {"p50", "p99", "p99.9", "max"};
std::int64_t stat_ns(const LatencySummary& s, int i);

// One measured run of one source at one rate.
struct WakeRun {
  std::string source;  // "cyclictest", "idle", "full"
  int repeat = 0;
  std::string error;   // non-empty: the run failed (and says why)
  LatencySummary wake{};
  // Ours only (cyclictest reports wake latency alone):
  LatencySummary compute{};
  LatencySummary cycle{};
  std::uint64_t overruns = 0;
  std::uint64_t ring_dropped = 0;
  std::uint64_t records_written = 0;
  std::string records_path;
  hal::ThreadFaults faults_before{};
  hal::ThreadFaults faults_after{};
  double duty = 0.0;  // sum of cycle time / run time (RT-throttling headroom)
  std::vector<std::uint64_t> wake_bins;  // 1 us bins, for the plot
};

struct RateResult {
  double rate_hz = 0.0;
  std::vector<WakeRun> runs;
};

struct ComputeRow {
  std::string law;  // "ASL-PD" or "plain PD"
  int joints = 0;
  int repetitions = 0;
  double median_ns = 0.0;
  double min_ns = 0.0;
  double max_ns = 0.0;
};

struct SuiteStatus {
  std::string name;
  bool ran = false;
  std::string note;  // why it did not run, or what it measured
};

struct Settings {
  double duration_s = 0.0;
  int repeats = 0;
  int priority = 0;          // SCHED_FIFO priority used for both (0: SCHED_OTHER)
  std::string policy;        // "SCHED_FIFO" or "SCHED_OTHER"
  int cpu = -1;
  int dma_latency_us = -1;
  std::string cyclictest;    // path, or empty
  std::string cyclictest_version;
};

struct Report {
  std::vector<std::pair<std::string, std::string>> machine;  // key, value
  Settings settings{};
  std::vector<std::string> rt_setup;   // what the loop's set-up applied (first run)
  std::vector<ComputeRow> compute;
  std::vector<RateResult> wake;
  std::vector<SuiteStatus> suites;
  std::vector<std::string> notes;      // said once: refusals, fallbacks, throttling
};

// Median (and spread) over the repeats of one source at one rate; the ratio
// ours / cyclictest is taken per repeat (runs interleaved) and then summarised.
struct Spread {
  double median = 0.0;
  double min = 0.0;
  double max = 0.0;
  int n = 0;
};
Spread spread_of(std::vector<double> values);
Spread stat_spread(const RateResult& r, const std::string& source, int stat);
Spread ratio_spread(const RateResult& r, const std::string& source, int stat);

void print_table(const Report& report);
bool write_json(const Report& report, const std::string& path);
// Returns "" on success, else why there is no plot.
std::string write_plot(const Report& report, const std::string& dir);

}  // namespace aslpd::timing
