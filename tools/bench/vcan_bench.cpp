// Lockstep over vcan next to the raw floor, in one run (not a test):
//  raw:      two processes, bare sockets: send the same 16-byte FD frame a
//            TORQUE is, the other side answers with the 24-byte frame a STATE
//            is; one round trip per tick (vcan_floor.hpp, shared with aslpd_timing).
//  lockstep: the production path: SimCanHal + TickExecutive + controller in
//            this process, `aslpd plant` as its own process.
// Both alternate for --repeats rounds of --ticks ticks; medians and the ratio
// are printed. Run where vcan0 exists:
//   tools/vm/with-vcan.sh -- build/release/tools/aslpd_vcan_bench
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "serial_study.hpp"
#include "vcan_floor.hpp"

namespace {

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Seconds for `ticks` raw round trips: the floor shared with aslpd_timing (vcan_floor.hpp).
double raw_round(const char* iface, long ticks) {
  std::vector<std::int64_t> cycle_ns(static_cast<std::size_t>(ticks));
  const std::string err = aslpd::bench::sim_lockstep_floor(iface, 2, cycle_ns);
  if (!err.empty()) {
    std::fprintf(stderr, "aslpd_vcan_bench: raw floor: %s\n", err.c_str());
    return -1.0;
  }
  double sum_ns = 0.0;
  for (const std::int64_t c : cycle_ns) sum_ns += static_cast<double>(c);
  return sum_ns * 1e-9;
}

// Seconds for `ticks` lockstep ticks of the serial study over the plant process.
double lockstep_round(const char* iface, const std::string& cli, long ticks) {
  const pid_t plant = aslpd::bench::spawn_plant(cli, iface, {});
  if (plant < 0) return -1.0;
  aslpd::tools::SerialStudyConfig cfg{};
  cfg.backend = aslpd::tools::Backend::kSimCan;
  cfg.iface = iface;
  cfg.iterations = 1;
  cfg.rate_hz = static_cast<double>(ticks) / 5.0;  // one 5 s iteration of `ticks` ticks
  cfg.trace_iterations.clear();
  aslpd::tools::SerialStudy study;
  std::string err;
  for (int attempt = 0; attempt < 50; ++attempt) {
    err = study.configure(cfg);
    if (err.empty() || !study.bus_unavailable()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  double dt = -1.0;
  if (err.empty()) {
    const double t0 = now_s();
    const aslpd::IterationReport r = study.run_iteration(0);
    dt = aslpd::ok(r.result) ? now_s() - t0 : -1.0;
  } else {
    std::fprintf(stderr, "aslpd_vcan_bench: %s\n", err.c_str());
  }
  aslpd::bench::stop_child(plant);
  return dt;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"lockstep ticks per second over vcan next to the raw socket floor"};
  std::string iface = "vcan0";
  std::string cli = ASLPD_CLI;
  long ticks = 5000;
  int repeats = 3;
  app.add_option("--iface", iface, "CAN interface");
  app.add_option("--aslpd", cli, "path of the aslpd program (for `aslpd plant`)");
  app.add_option("--ticks", ticks, "ticks per round")->check(CLI::Range(1000L, 10000000L));
  app.add_option("--repeats", repeats, "rounds of each, alternating")->check(CLI::Range(1, 50));
  CLI11_PARSE(app, argc, argv);
  if (const char* e = std::getenv("ASLPD_VCAN_IFACE")) iface = e;
  const char* path = std::getenv("ASLPD_VCAN_PATH");

  std::vector<double> raw_s, lock_s;
  for (int r = 0; r < repeats; ++r) {
    const double a = raw_round(iface.c_str(), ticks);
    const double b = lockstep_round(iface.c_str(), cli, ticks);
    if (a <= 0.0 || b <= 0.0) {
      std::fprintf(stderr, "aslpd_vcan_bench: round %d failed (raw %.3f s, lockstep %.3f s)\n", r,
                   a, b);
      return 1;
    }
    raw_s.push_back(a);
    lock_s.push_back(b);
    const auto n = static_cast<double>(ticks);
    std::printf("round %d: raw %.1f us/tick, lockstep %.1f us/tick\n", r, 1e6 * a / n, 1e6 * b / n);
  }
  const double raw_us = 1e6 * median(raw_s) / static_cast<double>(ticks);
  const double lock_us = 1e6 * median(lock_s) / static_cast<double>(ticks);
  std::printf("\nover %s (%s), %ld ticks x %d rounds, medians:\n", iface.c_str(),
              path != nullptr ? path : "native?", ticks, repeats);
  std::printf("  raw round trip (bare sockets, 16 B out / 24 B back): %8.1f us  %8.0f ticks/s\n",
              raw_us, 1e6 / raw_us);
  std::printf("  lockstep (SimCanHal + controller, aslpd plant)     : %8.1f us  %8.0f ticks/s\n",
              lock_us, 1e6 / lock_us);
  std::printf("  ratio lockstep / raw: %.2f  (goal <= 1.3)\n", lock_us / raw_us);
  return 0;
}
