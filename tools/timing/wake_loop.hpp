// Wake latency of the production loop: TickExecutive in kPaced mode on
// PosixClock (clock_nanosleep TIMER_ABSTIME), on its own thread with the
// real-time set-up applied there, a TelemetryRecorder as its CycleObserver,
// and this (non-real-time) thread draining the recorder's ring to a CSV.
//  - kIdle: the same executive and clock with no control work to speak of:
//    a no-op HAL and a 1-joint plain PD (the executive needs a controller;
//    its step is ~10 ns against a wake latency of us).
//  - kFull: the paper's serial study (SerialStudy: ASL-PD, guards, the
//    in-process HAL, RK4 serial-arm plant) driven by a paced executive.
#pragma once

#include <string>

#include "aslpd/hal/rt_setup.hpp"
#include "report.hpp"

namespace aslpd::timing {

enum class LoopKind { kIdle, kFull };

struct LoopOptions {
  LoopKind kind = LoopKind::kFull;
  double rate_hz = 1000.0;
  double duration_s = 5.0;
  hal::RtRequest rt{};
  int hist_max_us = 10000;           // 1 us bins up to here, then overflow
  std::size_t ring_capacity = 8192;  // records; a power of two
  std::string records_csv;           // "" : drain and count, write nothing
};

// rt_lines receives the set-up report, one line per requested step.
WakeRun run_loop(const LoopOptions& options, int repeat, std::vector<std::string>* rt_lines);

// Probes (on a throwaway thread) whether SCHED_FIFO at this priority is
// permitted here; the detail says why not.
bool fifo_permitted(int priority, std::string& detail);

}  // namespace aslpd::timing
