#include "production_loop.hpp"

#include <cstring>
#include <filesystem>
#include <fstream>

namespace aslpd::production {

namespace fs = std::filesystem;

InterfaceClass classify_can_interface(const std::string& ifname, const std::string& sysfs_net) {
  InterfaceClass c;
  std::error_code ec;
  const fs::path dir = fs::path(sysfs_net) / ifname;
  c.exists = !ifname.empty() && fs::exists(dir, ec);
  if (!c.exists) {
    // The backend refuses a missing interface itself (exit 4) before anything moves.
    c.why = "no such interface";
    return c;
  }
  if (fs::exists(dir / "device", ec)) {
    const fs::path driver = fs::read_symlink(dir / "device" / "driver", ec);
    c.why = ec ? std::string("a bus device") : "driver " + driver.filename().string();
    return c;
  }
  const bool vcan_name = ifname.rfind("vcan", 0) == 0 || ifname.rfind("vxcan", 0) == 0;
  c.is_virtual = vcan_name;
  c.why = vcan_name ? "virtual (vcan: no bus device)"
                    : "no bus device but not named vcan*: treated as real drives";
  return c;
}

bool real_drives(config::BackendKind kind, const InterfaceClass& iface) {
  return kind == config::BackendKind::kCia402 && iface.exists && !iface.is_virtual;
}

std::int64_t resolve_max_overruns(const config::TaskConfig& task, bool real) {
  if (task.max_overruns_given) return task.max_overruns;
  // A disturbed iteration on a real arm must not be learned from; simulation keeps every one.
  return real ? 0 : -1;
}

ExecutiveConfig executive_config(const config::TaskConfig& task, bool real) {
  ExecutiveConfig ec{};
  ec.rate_hz = task.rate_hz;
  ec.pacing = task.pacing;
  ec.max_overruns = resolve_max_overruns(task, real);
  ec.stale_policy = task.stale_policy;
  ec.stale_hold_max_ticks = task.stale_hold_max_ticks;
  return ec;
}

std::string pacing_refusal(Pacing pacing, bool real, const InterfaceClass& iface,
                           const std::string& interface, const char* option) {
  if (!real || pacing == Pacing::kPaced) return {};
  // Free-running on real drives sends torques as fast as the bus answers, off any grid.
  return "free-running on real drives (" + interface + ": " + iface.why +
         ") is refused: the loop on drives must be paced (" + option + ")";
}

hal::RtRequest rt_request(const config::RealtimeConfig& rt, bool real) {
  hal::RtRequest rq{};
  rq.lock_memory = rt.lock_memory;
  rq.fifo_priority = rt.priority;
  rq.cpu = rt.cpu;
  rq.dma_latency_us = rt.dma_latency_us;
  rq.strict = rt.strict && real;
  return rq;
}

std::string apply_realtime(hal::RtSetup& setup, const hal::RtRequest& rq, std::FILE* out) {
  const hal::RtReport rep = setup.apply(rq);
  std::string first_denied;
  for (int s = 0; s < static_cast<int>(hal::RtStep::kCount); ++s) {
    const auto step = static_cast<hal::RtStep>(s);
    const hal::RtStepReport& r = rep.step(step);
    if (r.outcome == hal::RtOutcome::kNotRequested) continue;
    std::string line = std::string("realtime: ") + hal::to_string(step) + " " +
                       hal::to_string(r.outcome);
    if (r.detail[0] != '\0') line += std::string(": ") + r.detail;
    if (r.error != 0) line += std::string(" (") + std::strerror(r.error) + ")";
    if (out != nullptr) std::fprintf(out, "%s\n", line.c_str());
    if (first_denied.empty() && r.outcome != hal::RtOutcome::kApplied &&
        r.outcome != hal::RtOutcome::kSkipped) {
      first_denied = line.substr(std::strlen("realtime: "));
    }
  }
  if (!rep.refused) return {};
  return "realtime.strict on real drives: " + first_denied +
         "; nothing was run (what was applied is undone)";
}

void print_timing_header(const ExecutiveConfig& ec, std::FILE* out) {
  if (ec.pacing == Pacing::kPaced) std::fprintf(out, " %8s %9s", "overruns", "late us");
  if (ec.stale_policy == StalePolicy::kHold) std::fprintf(out, " %6s", "stale");
  if (ec.pacing == Pacing::kPaced && ec.max_overruns >= 0) std::fprintf(out, " %9s", "committed");
}

void print_timing_row(const ExecutiveConfig& ec, const IterationReport& r, std::FILE* out) {
  if (ec.pacing == Pacing::kPaced) {
    std::fprintf(out, " %8lld %9.1f", static_cast<long long>(r.overruns),
                 1e-3 * static_cast<double>(r.max_wake_late_ns));
  }
  if (ec.stale_policy == StalePolicy::kHold) {
    std::fprintf(out, " %6lld", static_cast<long long>(r.stale_ticks));
  }
  if (ec.pacing == Pacing::kPaced && ec.max_overruns >= 0) {
    std::fprintf(out, " %9s", r.committed ? "yes" : "NO");
  }
}

void print_timing_summary(const ExecutiveConfig& ec, const std::vector<IterationReport>& reports,
                          std::FILE* out) {
  if (ec.pacing != Pacing::kPaced || reports.empty()) return;
  long long overruns = 0, stale = 0;
  std::int64_t late_ns = 0;
  int uncommitted = 0;
  for (const IterationReport& r : reports) {
    overruns += r.overruns;
    stale += r.stale_ticks;
    late_ns = r.max_wake_late_ns > late_ns ? r.max_wake_late_ns : late_ns;
    uncommitted += r.committed ? 0 : 1;
  }
  std::fprintf(out, "timing: %lld overrun%s in %zu iterations, latest wake %.1f us", overruns,
               overruns == 1 ? "" : "s", reports.size(), 1e-3 * static_cast<double>(late_ns));
  if (ec.max_overruns >= 0) {
    std::fprintf(out, ", %d not committed (max_overruns %lld)", uncommitted,
                 static_cast<long long>(ec.max_overruns));
  } else {
    std::fprintf(out, " (max_overruns: no limit)");
  }
  if (ec.stale_policy == StalePolicy::kHold) std::fprintf(out, ", %lld stale ticks held", stale);
  std::fprintf(out, "\n");
}

int last_committed_iteration(const std::vector<IterationReport>& reports) {
  for (auto it = reports.rbegin(); it != reports.rend(); ++it) {
    if (it->committed) return it->iteration;
  }
  return -1;
}

void print_validate_lines(const config::Config& c, std::FILE* out) {
  const bool cia = c.backend.kind == config::BackendKind::kCia402;
  const InterfaceClass iface =
      cia ? classify_can_interface(c.backend.bus.interface) : InterfaceClass{};
  const bool real = real_drives(c.backend.kind, iface);
  const std::int64_t max_overruns = resolve_max_overruns(c.task, real);
  std::string drives;
  if (cia) drives = ", " + c.backend.bus.interface + ": " + (real ? "real drives" : "not real drives") + " (" + iface.why + ")";
  std::fprintf(out, "  loop       %s%s", c.task.pacing == Pacing::kPaced ? "paced" : "free-running",
               drives.c_str());
  if (c.task.pacing == Pacing::kPaced) {
    if (max_overruns < 0) {
      std::fprintf(out, ", max_overruns no limit");
    } else {
      std::fprintf(out, ", max_overruns %lld%s", static_cast<long long>(max_overruns),
                   c.task.max_overruns_given ? "" : " (the default on real drives)");
    }
  }
  if (c.task.stale_policy == StalePolicy::kHold) {
    std::fprintf(out, ", stale samples held (at most %lld in a row)\n",
                 static_cast<long long>(c.task.stale_hold_max_ticks));
  } else {
    std::fprintf(out, ", a stale sample stops the run\n");
  }
  const config::RealtimeConfig& r = c.realtime;
  if (!r.given) {
    std::fprintf(out, "  realtime   not set up (no realtime section)\n");
    return;
  }
  std::string steps;
  const auto add = [&steps](const std::string& s) { steps += (steps.empty() ? "" : ", ") + s; };
  if (r.priority > 0) add("SCHED_FIFO " + std::to_string(r.priority));
  if (r.cpu >= 0) add("CPU " + std::to_string(r.cpu));
  if (r.lock_memory) add("mlockall");
  if (r.dma_latency_us >= 0) add("cpu_dma_latency " + std::to_string(r.dma_latency_us) + " us");
  if (steps.empty()) steps = "no step requested";
  std::fprintf(out, "  realtime   %s%s\n", steps.c_str(),
               !r.strict ? ""
               : real    ? "; strict: a denied step refuses the run"
                         : "; strict (applies on real drives only: here a denied step is printed)");
}

std::string uncommitted_message(const IterationReport& r, std::int64_t max_overruns) {
  const int j = r.iteration;
  return "iteration " + std::to_string(j) + ": " + std::to_string(r.overruns) +
         " overrun" + (r.overruns == 1 ? "" : "s") + " > max_overruns " +
         std::to_string(max_overruns) + ": not committed, the profile of iteration " +
         (j > 0 ? std::to_string(j - 1) : std::string("-1 (none: T^-1 = 0)")) + " is kept";
}

}  // namespace aslpd::production
