// The timing tool's results: every figure of one invocation, printed as a
// table, written as JSON, and plotted (gnuplot, when installed).
// Every suite adds its rows here and a SuiteStatus entry; suites that cannot
// run say why in the output. The CAN path's rows are CanSection below.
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
  std::string error;  // non-empty: the run failed (and says why)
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
  double duty = 0.0;                     // sum of cycle time / run time (RT-throttling headroom)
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
  int priority = 0;    // SCHED_FIFO priority used for both (0: SCHED_OTHER)
  std::string policy;  // "SCHED_FIFO" or "SCHED_OTHER"
  int cpu = -1;
  int dma_latency_us = -1;
  std::string cyclictest;  // path, or empty
  std::string cyclictest_version;
};

// Median [min..max] over repeats (ratios: taken per repeat, then summarised).
struct Spread {
  double median = 0.0;
  double min = 0.0;
  double max = 0.0;
  int n = 0;
};

// Per-cycle times of one CAN-path run (exact order statistics of the cycles).
struct CycleStats {
  std::uint64_t cycles = 0;
  std::int64_t p50_ns = 0;
  std::int64_t p99_ns = 0;
  std::int64_t max_ns = 0;
  double mean_ns = 0.0;
  double per_s = 0.0;  // cycles per second = 1e9 / mean
};
// Sorts `cycle_ns` (nearest-rank percentiles: p = v[ceil(p n) - 1]).
CycleStats cycle_stats(std::vector<std::int64_t> cycle_ns);
inline constexpr int kCanStats = 4;
inline constexpr const char* kCanStatNames[kCanStats] = {"p50", "p99", "max", "mean"};
double can_stat_ns(const CycleStats& s, int i);

// Bus load of the CiA 402 cyclic frames on classic CAN, worst-case stuffing,
// from cia402::bus_load (hal/cia402) for the PDO layout the run used.
struct BusFigures {
  int drives = 0;
  bool statusword_cyclic = false;
  double bitrate_bps = 0.0;
  int bits_per_cycle = 0;         // SYNC + every drive's cyclic PDOs
  double cycle_bus_time_s = 0.0;  // bits_per_cycle / bitrate
  double max_rate_hz = 0.0;       // the rate at which those frames alone fill the bus
  double rate_hz = 0.0;           // the rate the load below is for
  double load = 0.0;              // share of the bus at rate_hz, heartbeats included
};

struct CanRun {
  int repeat = 0;
  std::string error;  // non-empty: this repeat failed (says which side)
  CycleStats ours{};
  CycleStats floor{};
  // cia402: CPU of the peer thread per cycle (ours: the virtual drives; floor: the echo),
  // so the master's own share of a cycle can be told from the drives' (one vCPU: they add).
  double ours_peer_cpu_ns = 0.0;
  double floor_peer_cpu_ns = 0.0;
};

struct CanCase {
  std::string name;            // "lockstep" or "cia402"
  int drives = 0;              // joints (lockstep) or drives (cia402)
  std::string frames;          // what one cycle sends and receives
  double plant_rate_hz = 0.0;  // the period the plant / drives step by (the loop runs free)
  bool has_bus = false;        // cia402: bus figures below
  BusFigures bus{};
  std::vector<CanRun> runs;
};

// p50 / p99 / max of one latency, ns.
struct LatencyTriple {
  std::int64_t p50_ns = 0;
  std::int64_t p99_ns = 0;
  std::int64_t max_ns = 0;
};

// One paced CiA 402 run (sync_wire.hpp): the loop's wake latency and the SYNC's wire
// latency, both against the same deadlines.
struct SyncWireRun {
  int drives = 0;
  double rate_hz = 0.0;
  bool batched = false;
  int repeat = 0;
  std::string error;
  LatencyTriple wake{};  // wake - deadline (exact order statistics)
  LatencyTriple wire{};  // SYNC wire time - deadline (1 us histogram; max exact)
  std::uint64_t ticks = 0;
  std::uint64_t syncs = 0;        // SYNCs the tap paired with a tick
  std::uint64_t negative = 0;     // SYNC stamped before its deadline (should be 0)
  std::uint64_t tap_dropped = 0;  // the tap's ring + socket drops (should be 0)
  std::uint64_t rx_dropped = 0;   // the master's rx_dropped() rise during the run
  std::uint64_t overruns = 0;
};

struct CanSection {
  bool available = false;  // a CAN interface was there to measure on
  std::string why;         // "not available: no vcan0 (...)" when not
  std::string iface;
  std::string ran_in;  // "vm" (tools/vm/with-vcan.sh), "native", or "" (not said)
  int cycles = 0;
  int repeats = 0;
  std::vector<CanCase> cases;
  std::vector<SyncWireRun> sync_wire;  // paced runs, SYNC on the wire vs wake latency
};
// Over the repeats of one case: ours or floor ("ours" / "floor") of one stat, and
// the ratio ours / floor taken per repeat.
Spread can_spread(const CanCase& c, bool ours, int stat);
Spread can_ratio_spread(const CanCase& c, int stat);
void print_can_table(const CanSection& can);
std::string can_json(const CanSection& can);

struct Report {
  std::vector<std::pair<std::string, std::string>> machine;  // key, value
  Settings settings{};
  std::vector<std::string> rt_setup;  // what the loop's set-up applied (first run)
  std::vector<ComputeRow> compute;
  std::vector<RateResult> wake;
  CanSection can{};
  std::vector<SuiteStatus> suites;
  std::vector<std::string> notes;  // said once: refusals, fallbacks, throttling
};

Spread spread_of(std::vector<double> values);
Spread stat_spread(const RateResult& r, const std::string& source, int stat);
Spread ratio_spread(const RateResult& r, const std::string& source, int stat);

void print_table(const Report& report);
// JSON text of a string (quoted, escaped) and of a number (null when not finite).
std::string json_str(const std::string& s);
std::string json_num(double v);
bool write_json(const Report& report, const std::string& path);
// Returns "" on success, else why there is no plot.
std::string write_plot(const Report& report, const std::string& dir);

}  // namespace aslpd::timing
