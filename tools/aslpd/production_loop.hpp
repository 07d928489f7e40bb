// The production loop's set-up (issue 20, docs/timing.md), shared by `aslpd run` and
// `aslpd reproduce serial --backend cia402`:
//  - real drives: the cia402 backend on a CAN interface that is not a virtual one
//    (classify_can_interface: a kernel bus device behind the interface = real);
//  - on real drives the loop is paced (free-running refused, naming the option), a real-time
//    step denied under `strict` refuses the run (exit kExitRealtimeRefused), and an
//    iteration with an overrun is not committed unless task.max_overruns says otherwise;
//  - the loop thread's real-time set-up through hal::RtSetup, one printed line per step.
// Nothing here is on the tick path: it runs before the first tick and between iterations.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "aslpd/config/config.hpp"
#include "aslpd/executive.hpp"
#include "aslpd/hal/rt_setup.hpp"

namespace aslpd::production {

// Exit code of a run refused because a real-time step was denied under `strict` on real
// drives (after 5, docs/config.md "Exit codes").
inline constexpr int kExitRealtimeRefused = 6;

// What a CAN interface is, from sysfs (no socket needed). A vcan (or vxcan) interface has no
// /sys/class/net/IF/device link (it is a software device; its type is 280, ARPHRD_CAN, like
// a real controller's, so the type cannot tell them apart); a USB, PCI or SPI CAN
// controller has one, and its driver's name under device/driver. Rule: a device link =
// real drives; no device link and a name vcan* / vxcan* = virtual; no device link and any
// other name (slcan, a renamed vcan) = treated as real, the safe side (free-running refused,
// strict applies): rename a virtual interface vcan* to lift that.
struct InterfaceClass {
  bool exists = false;      // /sys/class/net/IF exists
  bool is_virtual = false;  // see above
  std::string why;          // "vcan (no bus device)", "driver gs_usb", ...
};
InterfaceClass classify_can_interface(const std::string& ifname,
                                      const std::string& sysfs_net = "/sys/class/net");

// cia402 on an interface classified real. Not the same as Config::real_arm_backend() (which
// is backend.virtual_drives: false, e.g. the real-arm rehearsal over vcan).
bool real_drives(config::BackendKind kind, const InterfaceClass& iface);

// task.max_overruns as the run uses it: the file's, else 0 on real drives, -1 elsewhere.
std::int64_t resolve_max_overruns(const config::TaskConfig& task, bool real_drives);

// The executive's policies from the task section (rate and pacing too).
ExecutiveConfig executive_config(const config::TaskConfig& task, bool real_drives);

// Non-empty: why this pacing may not run on real drives. `option` names the setting
// ("task.pacing: paced" for run, "--paced" for reproduce).
std::string pacing_refusal(Pacing pacing, bool real_drives, const InterfaceClass& iface,
                           const std::string& interface, const char* option);

// The RtSetup request of the section; strict only on real drives (elsewhere a denied step
// is printed and the run goes on).
hal::RtRequest rt_request(const config::RealtimeConfig& rt, bool real_drives);

// Applies `rq` on the calling thread (the loop's) and prints one line per requested step
// ("realtime: SCHED_FIFO applied: priority 80", "... not permitted: ... (Operation not
// permitted)"). Returns "" or, when strict refused the set-up, the refusal message.
std::string apply_realtime(hal::RtSetup& setup, const hal::RtRequest& rq, std::FILE* out);

// The iteration table's timing columns: overruns and the latest wake (us) when paced, held
// ticks with stale_policy hold; nothing otherwise (a free-running table is unchanged).
void print_timing_header(const ExecutiveConfig& ec, std::FILE* out);
void print_timing_row(const ExecutiveConfig& ec, const IterationReport& r, std::FILE* out);
// The summary's line: overruns in total, the latest wake, iterations not committed.
void print_timing_summary(const ExecutiveConfig& ec, const std::vector<IterationReport>& reports,
                          std::FILE* out);
// The iteration of the last committed report; -1 when none.
int last_committed_iteration(const std::vector<IterationReport>& reports);

// `aslpd validate`'s lines for the loop: pacing and its policies (with the real-drive rule
// resolved against sysfs now) and the realtime section.
void print_validate_lines(const config::Config& c, std::FILE* out);

// The message of an iteration not committed because of its overruns.
std::string uncommitted_message(const IterationReport& r, std::int64_t max_overruns);

}  // namespace aslpd::production
