// The virtual drives' front: construction, frame dispatch (NMT, SYNC, SDO, heartbeat of the
// master, RPDOs) to the concerns (object_dictionary, sdo_server, pdo_engine, state_machine,
// physics_coupling), the SYNC sequence, the wall-clock duties and the accessors.
#include "aslpd/sim/virtual_drives.hpp"

#include <cstring>

#include "node.hpp"

namespace aslpd::sim {

using namespace vd;

const char* to_string(DriveState s) {
  switch (s) {
    case DriveState::kNotReady:
      return "not ready to switch on";
    case DriveState::kSwitchOnDisabled:
      return "switch on disabled";
    case DriveState::kReady:
      return "ready to switch on";
    case DriveState::kSwitchedOn:
      return "switched on";
    case DriveState::kOperationEnabled:
      return "operation enabled";
    case DriveState::kQuickStopActive:
      return "quick stop active";
    case DriveState::kFault:
      return "fault";
  }
  return "?";
}

const char* to_string(Personality p) {
  switch (p) {
    case Personality::kStandard:
      return "standard";
    case Personality::kMinimalPdos:
      return "minimal-pdos";
    case Personality::kRoInterpolation:
      return "ro-interpolation";
    case Personality::kNoSpeedLimit:
      return "no-speed-limit";
    case Personality::kFixedMapping:
      return "fixed-mapping";
    case Personality::kFixedMappingShort:
      return "fixed-mapping-short";
    case Personality::kRpmVelocity:
      return "rpm-velocity";
    case Personality::kCyclicStatusOnly:
      return "cyclic-status-only";
    case Personality::kScaleMismatch:
      return "scale-mismatch";
    case Personality::kSlowBoot:
      return "slow-boot";
    case Personality::kSlowSdo:
      return "slow-sdo";
    case Personality::kTorqueIgnored:
      return "torque-ignored";
    case Personality::kCurrentLimit:
      return "current-limit";
    case Personality::kFaultedAtBoot:
      return "faulted-at-boot";
    case Personality::kFixedReactions:
      return "fixed-reactions";
  }
  return "?";
}

bool personality_from_string(const char* name, Personality& p) {
  if (name == nullptr) return false;
  for (Personality q : kPersonalities) {
    if (std::strcmp(name, to_string(q)) == 0) {
      p = q;
      return true;
    }
  }
  return false;
}

VirtualDrives::VirtualDrives(const VirtualDrivesConfig& cfg) : cfg_(cfg) {
  if (cfg_.count < 1) cfg_.count = 1;
  if (cfg_.count > kMaxVirtualDrives) cfg_.count = kMaxVirtualDrives;
  if (cfg_.wall_step_ns < kMinWallStepNs) cfg_.wall_step_ns = kMinWallStepNs;
  if (cfg_.wall_step_ns > kMaxWallStepNs) cfg_.wall_step_ns = kMaxWallStepNs;
  if (cfg_.wall_max_steps_per_call < 1) cfg_.wall_max_steps_per_call = 1;
  SerialArmParams p{};
  p.disturbance_scale = cfg.disturbance;
  plant_ = std::make_unique<SerialArmPlant>(p, cfg.substeps < 1 ? 1 : cfg.substeps);
  nodes_ = std::make_unique<Node[]>(static_cast<std::size_t>(cfg_.count));
  for (int i = 0; i < cfg_.count; ++i) {
    Node& n = nodes_[static_cast<std::size_t>(i)];
    n.p = cfg_.drive[i];
    // The drive's own values where the personality says they differ from the params.
    if (n.is(Personality::kScaleMismatch)) n.p.rated_torque_mNm /= 20u;
    if (n.is(Personality::kRpmVelocity)) n.p.velocity_units_per_rev_s = 60.0;
    nodes_[static_cast<std::size_t>(i)].comm_defaults();
    nodes_[static_cast<std::size_t>(i)].app_defaults();
  }
}

VirtualDrives::~VirtualDrives() = default;

std::int16_t VirtualDrives::enable_torque_pm(int i) const {
  return nodes_[static_cast<std::size_t>(i)].enable_torque_pm;
}
bool VirtualDrives::brake_applied(int i) const {
  return nodes_[static_cast<std::size_t>(i)].brake_applied();
}
std::uint32_t VirtualDrives::brake_drops(int i) const {
  return nodes_[static_cast<std::size_t>(i)].brake_drops;
}
std::int64_t VirtualDrives::brake_applied_ns(int i) const {
  return nodes_[static_cast<std::size_t>(i)].brake_applied_ns;
}
std::uint32_t VirtualDrives::enables(int i) const {
  return nodes_[static_cast<std::size_t>(i)].enables;
}

DriveState VirtualDrives::state(int i) const {
  return nodes_[static_cast<std::size_t>(i)].state;
}
std::uint8_t VirtualDrives::nmt_state(int i) const {
  return nodes_[static_cast<std::size_t>(i)].nmt;
}
std::uint16_t VirtualDrives::last_emcy(int i) const {
  return nodes_[static_cast<std::size_t>(i)].last_emcy;
}

void VirtualDrives::emit(const CanFrame& f) {
  if (out_ != nullptr && out_n_ < kMaxOut) out_[out_n_++] = f;
}

int VirtualDrives::boot(std::int64_t now_ns, CanFrame* out) {
  now_ns_ = now_ns;
  out_ = out;
  out_n_ = 0;
  advance_wall(now_ns);  // wall mode: the arm's clock starts here
  for (int i = 0; i < cfg_.count; ++i) boot_node(i, true, now_ns);
  out_ = nullptr;
  return out_n_;
}

// Each SYNC: first the arm advances one period with the torques latched at the previous
// SYNC, then the sample, the synchronous TPDOs, and the RPDOs received since the previous
// SYNC are latched. So a torque received after SYNC k acts from SYNC k+1.
void VirtualDrives::on_sync(std::int64_t now_ns) {
  last_sync_ns_ = now_ns;
  sync_seen_ = true;
  ++counters_.syncs;
  if (wall()) {
    // The arm is at now already (handle() caught up); a period is counted for FaultPlan's
    // steps as in SYNC-locked mode. What the catch-up bound left over makes the sample stale.
    if (!sample_only_ && !held_) {
      ++counters_.steps;
      inject_planned_fault();
    }
    const std::int64_t lag_ns = now_ns - wall_t_ns_;
    if (lag_ns >= cfg_.wall_step_ns && lag_ns > counters_.wall_sync_lag_max_ns)
      counters_.wall_sync_lag_max_ns = lag_ns;
  } else if (!sample_only_ && !held_) {
    step_physics();
    inject_planned_fault();
  }
  sample_only_ = false;
  sample_physics();
  send_sync_tpdos();
  latch_rpdos();
}

// FaultPlan: its fault at the plant step it names.
void VirtualDrives::inject_planned_fault() {
  const FaultPlan& f = cfg_.fault;
  if (f.kind != InjectedFault::kNone && counters_.steps == f.at_step) {
    for (int i = 0; i < cfg_.count; ++i) {
      Node& n = nodes_[static_cast<std::size_t>(i)];
      if (n.p.node_id != f.node) continue;
      if (f.kind == InjectedFault::kFault) enter_fault(i, f.emcy_code);
      if (f.kind == InjectedFault::kSilentTpdo) n.silent_tpdo = true;
      if (f.kind == InjectedFault::kSilentHeartbeat) n.silent_heartbeat = true;
      if (f.kind == InjectedFault::kAbsurdTpdo) n.position_jump = f.position_jump;
    }
  }
}

int VirtualDrives::handle(const CanFrame& in, std::int64_t now_ns, CanFrame* out) {
  now_ns_ = now_ns;
  out_ = out;
  out_n_ = 0;
  advance_wall(now_ns);  // wall mode: the arm up to the frame's arrival first
  if (in.is_error() || in.is_fd() || in.is_extended()) {
    ++counters_.foreign;
  } else if (in.id == 0x000) {
    on_nmt(in, now_ns);
  } else if (in.id == 0x080) {
    if (in.len <= 1)
      on_sync(now_ns);
    else
      ++counters_.malformed;
  } else {
    bool taken = false;
    for (int i = 0; i < cfg_.count; ++i) {
      Node& n = nodes_[static_cast<std::size_t>(i)];
      if (in.id == 0x600u + n.p.node_id) {
        const int first = out_n_;
        on_sdo(i, in, now_ns);
        hold_sdo_reply(i, static_cast<std::uint16_t>(in.data[1] | (in.data[2] << 8)), first,
                       now_ns);
        taken = true;
        break;
      }
      // Consumer heartbeat of the master (0x1016:1 = node << 16 | ms).
      const std::uint32_t hb = n.get(0x1016, 1);
      const std::uint32_t master = (hb >> 16) & 0x7Fu;
      if (master != 0 && in.id == 0x700u + master && in.len == 1) {
        n.last_master_hb_ns = now_ns;
        n.hb_expired = false;
        taken = true;  // every node consumes it: no break
        continue;
      }
      if (n.nmt != 0x05) continue;
      taken = receive_rpdo(i, in, now_ns) || taken;
    }
    // Heartbeats / TPDOs / EMCYs of other nodes, and our own frames, are simply not for us.
    if (!taken) ++counters_.foreign;
  }
  out_ = nullptr;
  return out_n_;
}

int VirtualDrives::poll(std::int64_t now_ns, CanFrame* out) {
  now_ns_ = now_ns;
  out_ = out;
  out_n_ = 0;
  advance_wall(now_ns);  // wall mode: the arm up to now, then the watchdogs
  for (int i = 0; i < cfg_.count; ++i) {
    Node& n = nodes_[static_cast<std::size_t>(i)];
    if (n.booting && now_ns >= n.boot_due_ns) finish_boot(i, now_ns);
    while (n.sdo_held > 0 && now_ns >= n.sdo_due_ns[0]) {
      emit(n.sdo_reply[0]);
      for (int h = 1; h < n.sdo_held; ++h) {
        n.sdo_reply[h - 1] = n.sdo_reply[h];
        n.sdo_due_ns[h - 1] = n.sdo_due_ns[h];
      }
      --n.sdo_held;
    }
    const std::uint32_t period_ms = n.get(0x1017, 0);
    if (period_ms > 0 && !n.silent_heartbeat && now_ns >= n.next_heartbeat_ns) {
      CanFrame f = frame(0x700u + n.p.node_id, 1);
      f.data[0] = n.nmt;
      emit(f);
      ++counters_.heartbeats_sent;
      n.next_heartbeat_ns = now_ns + ms_ns(period_ms);
    }
    const std::uint32_t hb = n.get(0x1016, 1);
    const std::uint32_t hb_ms = hb & 0xFFFFu;
    if (hb_ms > 0 && n.last_master_hb_ns > 0 && !n.hb_expired &&
        now_ns - n.last_master_hb_ns > ms_ns(hb_ms)) {
      n.hb_expired = true;
      ++counters_.heartbeat_timeouts;
      abort_connection(i, 0x8130);
    }
    const std::uint32_t ev_ms = n.get(0x1400, 5);
    if (n.nmt == 0x05 && ev_ms > 0 && n.last_rpdo_ns > 0 && !n.rpdo_expired &&
        now_ns - n.last_rpdo_ns > ms_ns(ev_ms)) {
      n.rpdo_expired = true;
      ++counters_.rpdo_timeouts;
      if (n.state == DriveState::kOperationEnabled || n.state == DriveState::kQuickStopActive) {
        abort_connection(i, 0x8250);
      } else {
        emcy(i, 0x8250);
      }
    }
  }
  out_ = nullptr;
  return out_n_;
}

}  // namespace aslpd::sim
