// NmtSupervisor: the CiA 301 network management of our own nodes. Boot-ups at bring-up
// (NMT reset communication to each of our nodes, never the broadcast: other nodes may share
// the bus), NMT start / stop, the master's heartbeat (produced every
// master_heartbeat_period_s while the master waits or idles), the drives' heartbeats
// (consumed: the time of the last one per drive, lost after heartbeat_timeout_s), and reboot
// detection (a boot-up after bring-up: the drive lost its configuration, or a second node
// answers on its id; remembered until the next activate(), past any fault reset).
//
// Costs. Bring-up: wait_boot_ups() sends n NMT frames and waits at most the largest
// boot_timeout_s (blocking, bounded), serving the heartbeat. Run time: on_heartbeat() is
// O(1) (dispatch, tick path); check_heartbeats() O(n) compares; service_heartbeat() a clock
// compare and at most one 1-byte frame per master_heartbeat_period_s. idle(for_s) blocks
// for exactly for_s (receives and dispatches meanwhile). Memory: kMaxDrives words, kMaxDrives
// flags + 4 references: 152 bytes (x86-64). No heap, no exceptions, no locks, no text.
#pragma once

#include <cstdint>

#include "aslpd/cia402/master/link.hpp"

namespace aslpd::cia402 {

class NmtSupervisor {
 public:
  // info: Cia402Hal's (kMaxDrives); active / running: its lifecycle flags (bring-up done;
  // run-time supervision armed), read, never written here.
  NmtSupervisor(Link& link, DriveInfo* info, const bool& active, const bool& running) noexcept
      : link_(link), info_(info), active_(active), running_(running) {}

  // Bring-up start: the master heartbeat is due now, no drive heartbeat seen yet.
  void start_supervision(std::int64_t now_ns);
  // Drains what was queued, resets communication of each of our nodes and waits for every
  // boot-up (kBootTimeout naming the first missing drive).
  Error wait_boot_ups();
  Error start_all();  // NMT start to each of our nodes
  void stop_all();    // NMT stop to each of our nodes, best effort

  // The master heartbeat when due (the next one a period later, or a period from now after
  // a pause longer than one period).
  void service_heartbeat(std::int64_t now_ns);
  std::int64_t next_heartbeat_ns() const { return next_heartbeat_ns_; }
  // False (and the fault kHeartbeatLost recorded) if a drive's heartbeat is overdue.
  bool check_heartbeats(std::int64_t now_ns);
  // Serves the heartbeat and dispatches what arrives for for_s (bounded); then, once
  // active, checks the drives' heartbeats (false: kHeartbeatLost recorded).
  bool idle(double for_s);

  // A heartbeat (or boot-up) of drive d in state st, from dispatch. Returns the error to
  // record (kUnexpectedBootUp, kLeftOperation while running), else kNone.
  Error on_heartbeat(int d, NmtState st, std::int64_t now_ns);

  void clear_reboots();
  bool reboot_seen(int d) const { return reboot_seen_[d]; }

 private:
  Link& link_;
  DriveInfo* info_;  // Cia402Hal's, kMaxDrives entries: nmt, booted
  const bool& active_;
  const bool& running_;
  std::int64_t next_heartbeat_ns_ = 0;
  std::int64_t last_heartbeat_ns_[kMaxDrives]{};
  bool reboot_seen_[kMaxDrives]{};
};

}  // namespace aslpd::cia402
