// aslpd_timing: the timing figures a control engineer checks before
// deploying, measured in one run on this machine, next to its own limits.
//   compute   controller step, N = 2, 6, 12, ASL-PD next to plain PD
//   wake      the production loop's wake latency (idle and full controller)
//             next to cyclictest at the same rate, policy, priority and
//             /dev/cpu_dma_latency; repeated, runs interleaved
//   CAN path  sim-protocol lockstep and the CiA 402 cycle (2 and 6 drives)
//             over vcan, each next to its raw-socket floor, and the CiA 402
//             bus load at 1 Mbit/s; each CiA 402 case also batched (sendmmsg /
//             recvmmsg), and paced runs with the SYNC's wire time next to the
//             loop's wake latency; "not available" without vcan0 (run it in
//             the VM: tools/timing.sh)
// Output: a table on stdout, <out>/timing.json, a histogram plot per rate.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "can_path.hpp"
#include "compute_bench.hpp"
#include "cyclictest_runner.hpp"
#include "machine.hpp"
#include "report.hpp"
#include "wake_loop.hpp"

namespace {

using namespace aslpd::timing;

struct Options {
  double duration_s = 8.0;
  std::vector<double> rates_hz{1000.0};
  int repeats = 3;
  int priority = 80;
  int cpu = -1;
  int dma_latency_us = 0;
  bool strict = false;
  bool no_mlock = false;
  std::size_t prefault_stack_kib = 256;
  std::string out = "out/timing";
  bool no_cyclictest = false;
  bool no_compute = false;
  bool no_plot = false;
  bool no_records = false;
  int compute_repetitions = 5;
  double compute_min_time_s = 0.05;
  bool no_wake = false;
  bool no_can = false;
  std::string iface = "vcan0";
  std::string aslpd_cli = ASLPD_CLI;
  int can_cycles = 2000;
  int can_repeats = 3;
  double sync_wire_rate_hz = 250.0;
};

void add_rt_notes(Report& rep, const Settings& st) {
  const std::string runtime = read_text("/proc/sys/kernel/sched_rt_runtime_us");
  const std::string period = read_text("/proc/sys/kernel/sched_rt_period_us");
  if (st.priority > 0 && !runtime.empty() && runtime != "-1") {
    rep.notes.push_back(
        "RT throttling is on (sched_rt_runtime_us " + runtime + " of " + period +
        "): SCHED_FIFO tasks are stopped for the rest of each period once they used that "
        "much; both loops sleep every cycle (duty below), so it does not engage here");
  }
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  CLI::App app{"aslpd_timing: compute cost, wake latency vs cyclictest (docs/timing.md)"};
  app.add_option("--duration-s", o.duration_s, "seconds per wake-latency run")
      ->check(CLI::Range(0.1, 3600.0));
  app.add_option("--rate-hz", o.rates_hz, "loop rate(s), e.g. --rate-hz 1000 4000")
      ->check(CLI::Range(1.0, 100000.0));
  app.add_option("--repeats", o.repeats, "runs per source and rate (interleaved)")
      ->check(CLI::Range(1, 100));
  app.add_option("--priority", o.priority, "SCHED_FIFO priority for both loops (0: SCHED_OTHER)")
      ->check(CLI::Range(0, 99));
  app.add_option("--cpu", o.cpu, "pin both loops to this CPU (-1: not pinned)")
      ->check(CLI::Range(-1, 63));
  app.add_option("--dma-latency-us", o.dma_latency_us,
                 "hold /dev/cpu_dma_latency here for both (-1: leave)")
      ->check(CLI::Range(-1, 100000));
  app.add_flag("--strict", o.strict, "refuse to run if any real-time step is not permitted");
  app.add_flag("--no-mlock", o.no_mlock, "skip mlockall in our loop (cyclictest still gets -m)");
  app.add_option("--prefault-stack-kib", o.prefault_stack_kib,
                 "stack to pre-fault on the loop thread")
      ->check(CLI::Range(0, 4096));
  app.add_option("--out", o.out, "output directory");
  app.add_flag("--no-cyclictest", o.no_cyclictest, "skip cyclictest (no ratios)");
  app.add_flag("--no-compute", o.no_compute, "skip the compute benchmarks");
  app.add_flag("--no-plot", o.no_plot, "skip the gnuplot histogram");
  app.add_flag("--no-records", o.no_records,
               "do not write per-cycle CSVs (the ring is still drained)");
  app.add_option("--compute-repetitions", o.compute_repetitions, "Google Benchmark repetitions")
      ->check(CLI::Range(1, 100));
  app.add_option("--compute-min-time-s", o.compute_min_time_s, "seconds per repetition")
      ->check(CLI::Range(0.001, 10.0));
  app.add_flag("--no-wake", o.no_wake, "skip the wake-latency runs (and cyclictest)");
  app.add_flag("--no-can", o.no_can, "skip the CAN path (bus load figures are still computed)");
  app.add_option("--iface", o.iface, "CAN interface for the CAN path (ASLPD_VCAN_IFACE overrides)");
  app.add_option("--aslpd", o.aslpd_cli, "the aslpd program (`aslpd plant` for the lockstep case)");
  app.add_option("--can-cycles", o.can_cycles, "cycles per CAN-path run")
      ->check(CLI::Range(100, 1000000));
  app.add_option("--can-repeats", o.can_repeats, "CAN-path runs per case (ours and floor each)")
      ->check(CLI::Range(1, 50));
  app.add_option("--sync-wire-rate-hz", o.sync_wire_rate_hz,
                 "rate of the paced SYNC-on-the-wire runs (capped at the plant rate)")
      ->check(CLI::Range(10.0, 10000.0));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  const auto t_start = std::chrono::steady_clock::now();
  if (std::system(("mkdir -p '" + o.out + "'").c_str()) != 0) {
    std::fprintf(stderr, "aslpd_timing: cannot create --out %s\n", o.out.c_str());
    return 2;
  }

  Report rep;
  rep.machine = describe_machine();
  Settings& st = rep.settings;
  st.duration_s = o.duration_s;
  st.repeats = o.repeats;
  st.cpu = o.cpu;
  st.dma_latency_us = o.dma_latency_us;
  st.priority = o.priority;
  if (o.priority > 0) {
    std::string why;
    if (!fifo_permitted(o.priority, why)) {
      if (o.strict) {
        std::fprintf(stderr, "aslpd_timing: SCHED_FIFO not permitted (%s); --strict: refusing\n",
                     why.c_str());
        return 3;
      }
      rep.notes.push_back(
          "SCHED_FIFO " + std::to_string(o.priority) + " not permitted (" + why +
          "): both loops and cyclictest run SCHED_OTHER (cyclictest 2.x refuses to run "
          "at all without that privilege: then there are no ratios)");
      st.priority = 0;
    }
  }
  st.policy = st.priority > 0 ? "SCHED_FIFO" : "SCHED_OTHER";
  add_rt_notes(rep, st);

  if (!o.no_compute) {
    std::fprintf(stderr, "compute: Google Benchmark, controller step...\n");
    rep.compute = run_compute_benchmarks({o.compute_repetitions, o.compute_min_time_s});
    rep.suites.push_back({"compute", true, "controller step, N = 2, 6, 12, ASL-PD and plain PD"});
  } else {
    rep.suites.push_back({"compute", false, "--no-compute"});
  }

  st.cyclictest = o.no_cyclictest ? "" : find_cyclictest();
  if (!st.cyclictest.empty()) {
    st.cyclictest_version = cyclictest_version(st.cyclictest);
  } else if (!o.no_cyclictest) {
    rep.notes.push_back(
        "cyclictest not found (apt-get install rt-tests; tools/install-deps.sh does): no ratios");
  }

  aslpd::hal::RtRequest rq{};
  rq.lock_memory = !o.no_mlock;
  rq.prefault_stack_kib = o.prefault_stack_kib;
  rq.fifo_priority = st.priority;
  rq.cpu = o.cpu;
  rq.dma_latency_us = o.dma_latency_us;
  rq.strict = o.strict;

  bool refused = false;
  for (const double rate : o.no_wake ? std::vector<double>{} : o.rates_hz) {
    RateResult rr;
    rr.rate_hz = rate;
    if (std::fabs(1e6 / rate - std::round(1e6 / rate)) > 1e-9) {
      rep.notes.push_back("cyclictest takes a whole-us interval: at " + std::to_string(rate) +
                          " Hz it runs at " + std::to_string(std::lround(1e6 / rate)) + " us");
    }
    const char* order[3] = {"cyclictest", "idle", "full"};
    for (int r = 0; r < o.repeats && !refused; ++r) {
      // Rotate the order per repeat so a drift in machine load is not
      // always charged to the same source, and reverse it every other three
      // repeats (C I F, I F C, F C I, then C F I, I C F, F I C): over six
      // repeats every source follows every other equally often. Rotation
      // alone has the idle loop run right after cyclictest two times in
      // three, so whatever cyclictest leaves behind (its exit, its
      // cpu_dma_latency release) would be charged to the idle loop.
      const int rot = r % 3;
      const bool reversed = (r / 3) % 2 == 1;
      for (int i = 0; i < 3; ++i) {
        const std::string src = order[reversed ? (rot - i + 3) % 3 : (i + rot) % 3];
        std::fprintf(stderr, "wake: %.0f Hz, repeat %d/%d, %s (%.1f s)\n", rate, r + 1, o.repeats,
                     src.c_str(), o.duration_s);
        if (src == "cyclictest") {
          if (st.cyclictest.empty()) continue;
          CyclicOptions co{st.cyclictest,    rate,  o.duration_s, st.priority, o.cpu,
                           o.dma_latency_us, 10000, o.out};
          rr.runs.push_back(run_cyclictest(co, r));
          continue;
        }
        LoopOptions lo{};
        lo.kind = src == "full" ? LoopKind::kFull : LoopKind::kIdle;
        lo.rate_hz = rate;
        lo.duration_s = o.duration_s;
        lo.rt = rq;
        if (!o.no_records) {
          lo.records_csv = o.out + "/cycles_" + std::to_string(std::lround(rate)) + "hz_" + src +
                           "_r" + std::to_string(r) + ".csv";
        }
        std::vector<std::string> lines;
        rr.runs.push_back(run_loop(lo, r, &lines));
        // The set-up is said once (first run); a refusal is said at once.
        if (rep.rt_setup.empty()) rep.rt_setup = lines;
        if (rr.runs.back().error == "strict real-time set-up refused") {
          for (const std::string& l : lines) std::fprintf(stderr, "  %s\n", l.c_str());
          refused = true;
          break;
        }
      }
    }
    rep.wake.push_back(std::move(rr));
  }
  for (const std::string& l : rep.rt_setup) {
    if (l.find("applied") == std::string::npos) rep.notes.push_back("loop set-up: " + l);
  }
  if (o.no_wake) {
    rep.suites.push_back({"wake", false, "--no-wake"});
  } else {
    rep.suites.push_back(
        {"wake", !refused,
         refused ? "strict real-time set-up refused" : "idle and full loop vs cyclictest"});
  }

  CanOptions co{};
  co.iface = o.iface;
  if (const char* e = std::getenv("ASLPD_VCAN_IFACE")) co.iface = e;
  if (const char* p = std::getenv("ASLPD_VCAN_PATH"))
    co.ran_in = p;  // set by tools/vm/with-vcan.sh
  co.aslpd_cli = o.aslpd_cli;
  co.cycles = o.can_cycles;
  co.repeats = o.can_repeats;
  co.sync_wire_rate_hz = o.sync_wire_rate_hz;
  co.rate_hz = o.rates_hz.front();
  if (o.no_can || refused) co.skip_why = o.no_can ? "--no-can" : "strict real-time set-up refused";
  run_can_path(co, rep.can);
  const std::string can_note =
      rep.can.available ? "over " + rep.can.iface + (rep.can.ran_in == "vm" ? ", ran in VM" : "")
                        : rep.can.why;
  rep.suites.push_back({"can_lockstep", rep.can.available, can_note});
  rep.suites.push_back({"cia402_cycle", rep.can.available, can_note});
  rep.suites.push_back(
      {"cia402_bus_load", true, "computed from the PDO layout (cia402::bus_load)"});

  print_table(rep);
  std::printf("\nloop set-up (first run):\n");
  for (const std::string& l : rep.rt_setup) std::printf("  %s\n", l.c_str());
  const std::string json = o.out + "/timing.json";
  if (!write_json(rep, json)) {
    std::fprintf(stderr, "aslpd_timing: cannot write %s\n", json.c_str());
    return 3;
  }
  std::printf("json: %s\n", json.c_str());
  if (!o.no_plot) {
    const std::string why = write_plot(rep, o.out);
    if (!why.empty()) std::printf("plot: skipped: %s\n", why.c_str());
  }
  const double took_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  std::printf("took %.1f s\n", took_s);
  return refused ? 3 : 0;
}
