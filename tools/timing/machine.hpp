// The machine a timing run measured: CPU, kernel, the preemption model that
// is really in force, virtualisation, scheduler limits. A PREEMPT_DYNAMIC
// kernel prints PREEMPT_DYNAMIC in `uname -v` whatever model is active, so
// the model comes from /sys/kernel/realtime, debugfs's sched/preempt, the
// boot command line, or (last, marked as a build default) the kernel config.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace aslpd::timing {

std::vector<std::pair<std::string, std::string>> describe_machine();

// Reads a small file whole, "" when unreadable; trailing newline stripped.
std::string read_text(const std::string& path);
// Runs a shell command and returns its stdout ("" on failure).
std::string run_capture(const std::string& command);

}  // namespace aslpd::timing
