// The CAN path, measured over a real CAN interface (vcan0; in the VM of
// docs/vcan-vm.md where the host kernel has none), each case next to its
// raw-socket floor (tools/bench/vcan_floor.hpp) in the same run:
//  - lockstep: the sim protocol. Ours: SimCanHal + paper controller + free-
//    running TickExecutive here, `aslpd plant` as its own process.
//  - cia402: SYNC + RPDOs + TPDOs. Ours: the real Cia402Hal (bring-up, then
//    the cyclic exchange) + controller + free-running TickExecutive here, the
//    virtual drives (sim/virtual_drives; two nodes per serial arm, so 6 drives
//    are three arms) answering from a thread on their own socket.
// A cycle is tick to tick: torque written (RPDOs + SYNC / TORQUE sent) to the
// next tick's torque written, so it holds the wait for the replies and the
// tick's work. Ours and floor alternate per repeat, order rotated.
#pragma once

#include <string>
#include <vector>

#include "aslpd/cia402/cia402_hal.hpp"
#include "report.hpp"

namespace aslpd::timing {

struct CanOptions {
  std::string iface = "vcan0";
  std::string aslpd_cli;  // the `aslpd` program, for `aslpd plant`
  int cycles = 2000;
  int repeats = 3;
  double rate_hz = 1000.0;  // plant period; cia402 steps down to what the bus carries
  std::vector<int> drive_counts{2, 6};
  // The paced SYNC-on-the-wire runs (sync_wire.hpp) run at min(plant rate, this): in the
  // emulated VM a 1 kHz paced loop next to its drives' thread falls behind for good
  // after one slow cycle (late ticks are not skipped), and then every figure is backlog.
  double sync_wire_rate_hz = 250.0;
  std::string ran_in;    // "vm" / "native" (tools/vm/with-vcan.sh says), or ""
  std::string skip_why;  // non-empty: computed figures only, this is why
};

// The CiA 402 configuration measured for `drives` drives: paper_cia402_config()'s
// drive repeated with node ids 1..drives.
cia402::Cia402Config timing_cia402_config(int drives);
// The bus figures of that layout at rate_hz: what Cia402Hal::configure computes
// (cia402::bus_load) for its PDO layout, read back from a configured HAL.
BusFigures cia402_bus_figures(const cia402::Cia402Config& cfg, double rate_hz);
// The highest rate <= rate_hz (in 50 Hz steps below it) whose load the HAL accepts.
double cia402_plant_rate_hz(const cia402::Cia402Config& cfg, double rate_hz);

// Fills `out`: the bus figures always; the measured runs only when `iface`
// opens (else out.available = false and out.why says why).
void run_can_path(const CanOptions& options, CanSection& out);

}  // namespace aslpd::timing
