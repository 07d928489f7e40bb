// cyclictest (rt-tests) as the machine's own floor: run with the same rate,
// policy, priority, affinity and /dev/cpu_dma_latency as our loop, and its
// 1 us histogram read back into the same LatencyHistogram type, so both
// sides' percentiles come from the same code.
#pragma once

#include <string>

#include "report.hpp"

namespace aslpd::timing {

struct CyclicOptions {
  std::string path;  // the cyclictest binary
  double rate_hz = 1000.0;
  double duration_s = 5.0;
  int priority = 80;  // 0: SCHED_OTHER
  int cpu = -1;
  int dma_latency_us = 0;  // -1: leave /dev/cpu_dma_latency alone (--laptop)
  int hist_max_us = 10000;
  std::string work_dir;  // histogram and log files go here
};

// "" when not installed.
std::string find_cyclictest();
std::string cyclictest_version(const std::string& path);

// Fills run.wake and run.wake_bins; run.error on failure.
WakeRun run_cyclictest(const CyclicOptions& options, int repeat);

}  // namespace aslpd::timing
