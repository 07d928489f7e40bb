#include "cyclictest_runner.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <utility>
#include <vector>

#include "machine.hpp"

namespace aslpd::timing {

std::string find_cyclictest() {
  const char* env = std::getenv("PATH");
  std::istringstream in(std::string(env != nullptr ? env : "") +
                        ":/usr/bin:/usr/sbin:/usr/local/bin");
  for (std::string dir; std::getline(in, dir, ':');) {
    const std::string p = dir + "/cyclictest";
    if (!dir.empty() && access(p.c_str(), X_OK) == 0) return p;
  }
  return "";
}

std::string cyclictest_version(const std::string& path) {
  // "cyclictest V 2.40" is the first line of --help.
  const std::string out = run_capture("'" + path + "' --help 2>&1 | head -1");
  const auto v = out.find(" V ");
  return v == std::string::npos ? out : out.substr(v + 3);
}

WakeRun run_cyclictest(const CyclicOptions& o, int repeat) {
  WakeRun run{};
  run.source = "cyclictest";
  run.repeat = repeat;
  const long interval_us = std::lround(1e6 / o.rate_hz);
  const long loops = std::lround(o.duration_s * o.rate_hz);
  const std::string stem = o.work_dir + "/cyclictest_" + std::to_string(std::lround(o.rate_hz)) +
                           "hz_r" + std::to_string(repeat);
  std::ostringstream cmd;
  cmd << "'" << o.path << "' -q -m -i " << interval_us << " -l " << loops << " -h " << o.hist_max_us
      << " --histfile='" << stem << ".hist'";
  if (o.priority > 0) {
    cmd << " --policy=fifo -p " << o.priority;
  } else {
    cmd << " --policy=other";  // -p would switch it back to SCHED_FIFO
  }
  if (o.cpu >= 0) cmd << " -a " << o.cpu;
  // cyclictest writes 0 to /dev/cpu_dma_latency unless told otherwise.
  if (o.dma_latency_us >= 0) {
    cmd << " --latency=" << o.dma_latency_us;
  } else {
    cmd << " --laptop";
  }
  cmd << " >'" << stem << ".log' 2>&1";
  if (const int rc = std::system(cmd.str().c_str()); rc != 0) {
    // Its last words say why (e.g. it cannot run at all without SCHED_FIFO
    // privilege: "Unable to change scheduling policy!").
    const std::string last = run_capture("tail -2 '" + stem + ".log' | tr '\\n' ' '");
    run.error = "cyclictest exited " + std::to_string(rc) + ": " + last + "(" + stem + ".log)";
    return run;
  }

  // The histfile: "NNNNNN count" per 1 us bin, then "# Max Latencies: N"
  // and "# Histogram Overflows: N" lines (one column per thread; one thread).
  std::ifstream in(stem + ".hist");
  if (!in) {
    run.error = "no histogram from cyclictest (" + stem + ".hist)";
    return run;
  }
  std::vector<std::uint64_t> bins(static_cast<std::size_t>(o.hist_max_us), 0);
  long long max_us = -1;
  unsigned long long overflows = 0;
  for (std::string line; std::getline(in, line);) {
    if (line.empty()) continue;
    if (line[0] == '#') {
      if (line.rfind("# Max Latencies:", 0) == 0) max_us = std::atoll(line.c_str() + 16);
      if (line.rfind("# Histogram Overflows:", 0) == 0)
        overflows = std::strtoull(line.c_str() + 22, nullptr, 10);
      continue;
    }
    std::istringstream ls(line);
    long long bin = -1;
    unsigned long long count = 0;
    if (ls >> bin >> count && bin >= 0 && bin < o.hist_max_us)
      bins[static_cast<std::size_t>(bin)] = count;
  }
  std::vector<std::uint64_t> storage(bins.size(), 0);
  telemetry::LatencyHistogram h;
  (void)h.configure(storage, 1000);
  for (std::size_t i = 0; i < bins.size(); ++i)
    h.record_n(static_cast<std::int64_t>(i) * 1000, bins[i]);
  if (max_us >= 0) {
    if (overflows > 0) h.record_n(max_us * 1000, overflows);
    h.set_max_ns(max_us * 1000);
  }
  run.wake = summarize(h);
  run.wake_bins = std::move(bins);
  if (run.wake.count == 0) run.error = "cyclictest histogram empty (see " + stem + ".log)";
  return run;
}

}  // namespace aslpd::timing
