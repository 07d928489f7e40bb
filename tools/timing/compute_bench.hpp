// Compute figures: the controller step for N = 2, 6, 12 joints, ASL-PD next
// to plain PD (same guards and limits, feedforward store off), through Google
// Benchmark in this process. Registered here rather than taken from
// aslpd_bench so one command gives every figure.
#pragma once

#include <vector>

#include "report.hpp"

namespace aslpd::timing {

struct ComputeOptions {
  int repetitions = 5;
  double min_time_s = 0.05;  // per repetition
};

std::vector<ComputeRow> run_compute_benchmarks(const ComputeOptions& options);

}  // namespace aslpd::timing
