// NmtSupervisor (master/nmt_supervisor.hpp): boot-ups, NMT commands to our nodes only, the
// heartbeats both ways, reboot detection.
#include "aslpd/cia402/master/nmt_supervisor.hpp"

#include "aslpd/cia402/cia402_hal.hpp"

namespace aslpd::cia402 {

void NmtSupervisor::start_supervision(std::int64_t now_ns) {
  next_heartbeat_ns_ = now_ns;
  for (int d = 0; d < link_.cfg().drives; ++d) last_heartbeat_ns_[d] = 0;
}

void NmtSupervisor::clear_reboots() {
  for (int d = 0; d < kMaxDrives; ++d) reboot_seen_[d] = false;
}

void NmtSupervisor::service_heartbeat(std::int64_t now_ns) {
  if (now_ns < next_heartbeat_ns_) return;
  const Cia402Config& cfg = link_.cfg();
  (void)link_.send(heartbeat(cfg.master_node_id, NmtState::kOperational));
  next_heartbeat_ns_ += Link::ns(cfg.master_heartbeat_period_s);
  if (next_heartbeat_ns_ <= now_ns)
    next_heartbeat_ns_ = now_ns + Link::ns(cfg.master_heartbeat_period_s);
}

bool NmtSupervisor::check_heartbeats(std::int64_t now_ns) {
  const Cia402Config& cfg = link_.cfg();
  for (int d = 0; d < cfg.drives; ++d) {
    if (last_heartbeat_ns_[d] > 0 &&
        now_ns - last_heartbeat_ns_[d] > Link::ns(cfg.drive[d].heartbeat_timeout_s)) {
      link_.fail(Error::kHeartbeatLost, d);
      return false;
    }
  }
  return true;
}

bool NmtSupervisor::idle(double for_s) {
  const std::int64_t until = link_.now_ns() + Link::ns(for_s);
  for (;;) {
    const std::int64_t now = link_.now_ns();
    if (now >= until) break;
    service_heartbeat(now);
    const std::int64_t wake = next_heartbeat_ns_ < until ? next_heartbeat_ns_ : until;
    (void)link_.pump(wake);
  }
  return !active_ || check_heartbeats(link_.now_ns());
}

Error NmtSupervisor::on_heartbeat(int d, NmtState st, std::int64_t now_ns) {
  ++link_.counters().heartbeats_received;
  last_heartbeat_ns_[d] = now_ns;
  info_[d].nmt = st;
  if (st == NmtState::kBootUp) {
    info_[d].booted = true;
    // After bring-up a boot-up means the drive lost its configuration (or another node
    // answers on its id), also between iterations, when no fault is recorded:
    // prepare_iteration refuses to start on it (reboot_seen_ outlives its fault reset).
    if (active_) reboot_seen_[d] = true;
    if (running_) return Error::kUnexpectedBootUp;
  } else if (running_ && st != NmtState::kOperational) {
    return Error::kLeftOperation;
  }
  return Error::kNone;
}

Error NmtSupervisor::start_all() {
  const Cia402Config& cfg = link_.cfg();
  for (int d = 0; d < cfg.drives; ++d) {
    if (const Error e = link_.send(nmt(NmtCommand::kStart, cfg.drive[d].node_id));
        e != Error::kNone) {
      return e;
    }
  }
  return Error::kNone;
}

void NmtSupervisor::stop_all() {
  const Cia402Config& cfg = link_.cfg();
  for (int d = 0; d < cfg.drives; ++d)
    (void)link_.send(nmt(NmtCommand::kStop, cfg.drive[d].node_id));
}

Error NmtSupervisor::wait_boot_ups() {
  const Cia402Config& cfg = link_.cfg();
  const std::int64_t start = link_.now_ns();
  // Boot-ups queued before our reset (a drive that powered up earlier) say nothing
  // about the reset we are about to ask for: drain them first.
  while (link_.pump(link_.now_ns()) == hal::BusResult::kOk) {
  }
  for (int d = 0; d < cfg.drives; ++d) info_[d].booted = false;
  // Each of our nodes, never the broadcast (node 0): other nodes may share the bus.
  for (int d = 0; d < cfg.drives; ++d) {
    if (const Error e = link_.send(nmt(NmtCommand::kResetCommunication, cfg.drive[d].node_id));
        e != Error::kNone) {
      return e;
    }
  }
  for (;;) {
    int missing = -1;
    for (int d = 0; d < cfg.drives; ++d) {
      if (!info_[d].booted) {
        missing = d;
        break;
      }
    }
    if (missing < 0) return Error::kNone;
    const std::int64_t until = start + Link::ns(cfg.drive[missing].boot_timeout_s);
    const std::int64_t now = link_.now_ns();
    if (now >= until) {
      link_.fail(Error::kBootTimeout, missing);
      return Error::kBootTimeout;
    }
    service_heartbeat(now);
    const std::int64_t wake = next_heartbeat_ns_ < until ? next_heartbeat_ns_ : until;
    const hal::BusResult r = link_.pump(wake);
    if (r != hal::BusResult::kOk && r != hal::BusResult::kTimeout) {
      link_.fail(r == hal::BusResult::kBusOff ? Error::kBusOff : Error::kReceiveFailed, missing);
      return link_.fault().error;
    }
  }
}

}  // namespace aslpd::cia402
