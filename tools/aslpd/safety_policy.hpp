// The hardware policies of `aslpd run` that are decided outside the loop (issue 14), as
// functions of plain values so that tests reach them without a bus:
//  - a resumed profile on a real arm must not continue past the beta cap;
//  - after a safe stop on cia402, which drives confirmed their safe state, and the exit code
//    an unconfirmed stop gives (kExitSafeStopUnconfirmed, docs/config.md).
// Included by cmd_run.cpp and the tests; nothing here is on the tick path.
#pragma once

#include <cstdio>
#include <string>

#include "aslpd/cia402/cia402_hal.hpp"
#include "aslpd/gain_schedule.hpp"

namespace aslpd::cli::safety {

// A safe stop some drive did not confirm: the arm may not be held. Takes precedence over a
// fault (3) and a signal (128 + n): it is what the operator must look at first.
inline constexpr int kExitSafeStopUnconfirmed = 5;

// Empty when resuming at `next_iteration` is allowed; else why not. `law` is the file's
// schedule without its cap (what beta would be), `cap_beta` the cap in force (the explicit
// controller.schedule.cap or the gain bound). Beyond the cap every further iteration would
// learn at a gain the run was bounded below, so a real arm refuses instead of saturating.
inline std::string resume_refusal(const ScheduleConfig& law, double cap_beta, int next_iteration) {
  ScheduleConfig uncapped = law;
  uncapped.cap = __builtin_huge_val();
  GainSchedule s;
  if (!ok(s.configure(uncapped))) return {};  // the loader refused it already
  const double next = s.beta(next_iteration);
  if (!(next > cap_beta)) return {};
  char text[320];
  std::snprintf(text, sizeof text,
                "the profile resumes at iteration %d, where beta(%d) = %g exceeds the cap %g on a "
                "real arm (cia402, virtual_drives false): refused; start from PD "
                "(profile.load: false) or raise the cap within the gain bound",
                next_iteration, next_iteration, next, cap_beta);
  return text;
}

// Drive d's state after the safe stop counts as safe as hal/cia402 counts it
// (Cia402Hal::request_safe_stop): quick stop active, or no power stage enabled.
inline bool safe_power_state(cia402::PowerState s) {
  using cia402::PowerState;
  return s == PowerState::kQuickStopActive || s == PowerState::kSwitchOnDisabled ||
         s == PowerState::kFault || s == PowerState::kFaultReactionActive ||
         s == PowerState::kReadyToSwitchOn || s == PowerState::kNotReadyToSwitchOn;
}

struct SafeStopOutcome {
  int drives = 0;
  bool confirmed[cia402::kMaxDrives]{};
  int node_id[cia402::kMaxDrives]{};
  bool all_confirmed() const {
    for (int d = 0; d < drives; ++d) {
      if (!confirmed[d]) return false;
    }
    return true;
  }
};

// Read after the safe stop, before deactivate() (which moves the drives on).
inline SafeStopOutcome safe_stop_outcome(const cia402::Cia402Hal& hal) {
  SafeStopOutcome o{};
  o.drives = hal.joints();
  for (int d = 0; d < o.drives && d < cia402::kMaxDrives; ++d) {
    o.confirmed[d] = safe_power_state(hal.info(d).state);
    o.node_id[d] = hal.config().drive[d].node_id;
  }
  return o;
}

// "safe stop confirmed by drive 1 (node 1), unconfirmed by drive 2 (node 2)".
inline std::string describe(const SafeStopOutcome& o) {
  std::string yes, no;
  for (int d = 0; d < o.drives; ++d) {
    std::string& list = o.confirmed[d] ? yes : no;
    list += (list.empty() ? "" : ", ") + std::string("drive ") + std::to_string(d + 1) +
            " (node " + std::to_string(o.node_id[d]) + ")";
  }
  std::string s = "safe stop";
  if (!yes.empty()) s += " confirmed by " + yes;
  if (!no.empty()) s += std::string(yes.empty() ? "" : ",") + " unconfirmed by " + no;
  return s;
}

// The run's exit code once the stop's outcome is known.
inline int exit_code_after_stop(int rc, const SafeStopOutcome& o) {
  return o.all_confirmed() ? rc : kExitSafeStopUnconfirmed;
}

}  // namespace aslpd::cli::safety
