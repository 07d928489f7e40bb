// The test rig of the CiA 402 master tests: two virtual drives (nodes 1 and 2, optionally
// with an injected fault) connected to the master in memory (Loopback, simulated clock), and
// the master's configuration: the paper's drives with watchdog times for the simulated clock.
#pragma once

#include <memory>
#include <string>

#include "aslpd/cia402/cia402_hal.hpp"
#include "aslpd/sim/virtual_drives.hpp"
#include "loopback.hpp"
#include "serial_study.hpp"

namespace aslpd::testing {

struct Cia402Rig {
  sim::VirtualDrivesConfig vcfg{};
  std::unique_ptr<sim::VirtualDrives> vd;
  std::unique_ptr<Loopback> bus;
  cia402::Cia402Config cfg = tools::paper_cia402_config();
  explicit Cia402Rig(const sim::FaultPlan& f = {}) {
    vcfg.drive[0].node_id = 1;
    vcfg.drive[1].node_id = 2;
    vcfg.fault = f;
    // The simulated clock needs no VM margin: the watchdog times the tests assume.
    cfg.rpdo_timeout_s = 0.5;
    cfg.tpdo_timeout_s = 0.25;
    cfg.master_heartbeat_timeout_s = 1.0;
    cfg.drive[0].heartbeat_timeout_s = cfg.drive[1].heartbeat_timeout_s = 1.0;
    rebuild();
  }
  // The drives (and the bus to them) anew from vcfg: for a test that changes the drives.
  void rebuild() {
    bus.reset();
    vd = std::make_unique<sim::VirtualDrives>(vcfg);
    bus = std::make_unique<Loopback>(*vd);
  }
};

// The master's fault as the CLI prints it.
inline std::string text(const cia402::Cia402Fault& f) {
  char buf[256];
  return cia402::format_fault(f, buf, sizeof buf);
}

}  // namespace aslpd::testing
