#include "aslpd/hal/sim_can_hal.hpp"

#include <cmath>

namespace aslpd::hal {

namespace sp = simproto;

SimCanHal::SimCanHal(CanBus& bus, const SimCanConfig& cfg) : bus_(bus), cfg_(cfg) {}

Code SimCanHal::configure(double period_s) {
  configured_ = false;
  if (cfg_.joints < 1 || cfg_.joints > kMaxJoints || cfg_.joints > sp::kMaxJoints) {
    return Code::kConfigJointCount;
  }
  if (!(period_s > 0.0) || !std::isfinite(period_s)) return Code::kConfigRate;
  if (!(cfg_.reply_timeout_s > 0.0)) return Code::kConfigLimitInvalid;
  timeout_ns_ = static_cast<std::int64_t>(cfg_.reply_timeout_s * 1e9);
  sp::Select s{};
  s.robot = cfg_.robot;
  s.substeps = cfg_.substeps;
  s.disturbance = cfg_.disturbance;
  s.period_s = period_s;
  if (bus_.send(sp::encode_select(s), deadline()) != BusResult::kOk) return Code::kHalWriteFailed;
  ++counters_.frames_sent;
  sp::Ack a{};
  if (const Code c = wait_ack(static_cast<std::uint8_t>(sp::kIdSelect & 0xFFu), a); !ok(c)) return c;
  if (a.status != 0 || a.joints != cfg_.joints) return Code::kHalDeviceFault;
  configured_ = true;
  return Code::kOk;
}

Code SimCanHal::activate() {
  if (!configured_) return Code::kConfigNotConfigured;
  active_ = true;
  return Code::kOk;
}

Code SimCanHal::wait_ack(std::uint8_t command, sp::Ack& out) {
  const std::int64_t until = deadline();
  for (;;) {
    const BusResult r = bus_.receive(rx_, until);
    if (r == BusResult::kTimeout) {
      ++counters_.timeouts;
      return Code::kHalTimeout;
    }
    if (r != BusResult::kOk) return Code::kHalReadFailed;
    if (rx_.id == sp::kIdAck && sp::decode_ack(rx_, out) == sp::Reject::kNone &&
        out.command == command) {
      return Code::kOk;
    }
    ++counters_.unexpected;  // e.g. a state frame left over from before
  }
}

Code SimCanHal::wait_state(std::uint32_t tick) {
  const int parts = sp::state_parts(cfg_.joints);
  const unsigned all = (1u << parts) - 1u;
  unsigned seen = 0;
  const std::int64_t until = deadline();
  while (seen != all) {
    const BusResult r = bus_.receive(rx_, until);
    if (r == BusResult::kTimeout) {
      ++counters_.timeouts;
      return Code::kHalTimeout;
    }
    if (r != BusResult::kOk) return Code::kHalReadFailed;
    if (rx_.id != sp::kIdState) {
      ++counters_.unexpected;
      continue;
    }
    sp::StateHeader h{};
    double q[sp::kMaxJoints];
    double v[sp::kMaxJoints];
    if (sp::decode_state(rx_, cfg_.joints, h, q, v) != sp::Reject::kNone) {
      ++counters_.rejected_malformed;
      continue;
    }
    if (h.index != tick) {
      ++counters_.rejected_stale;
      continue;
    }
    const int first = h.part * sp::kJointsPerStateFrame;
    const int last = first + sp::kJointsPerStateFrame < cfg_.joints ? first + sp::kJointsPerStateFrame
                                                                    : cfg_.joints;
    for (int i = first; i < last; ++i) {
      q_[i] = q[i];
      v_[i] = v[i];
    }
    seen |= 1u << h.part;
  }
  ++counters_.states_received;
  have_tick_ = tick;
  have_state_ = true;
  return Code::kOk;
}

Code SimCanHal::prepare_iteration(const JointVector& q0_rad, const JointVector& qdot0_rad_s) {
  if (!configured_) return Code::kConfigNotConfigured;
  if (!active_) return Code::kConfigState;
  const int n = cfg_.joints;
  if (q0_rad.size() != n || qdot0_rad_s.size() != n) return Code::kConfigJointCount;
  ++iteration_index_;
  have_state_ = false;
  prepared_ = false;
  for (int p = 0; p < sp::state_parts(n); ++p) {
    const CanFrame f =
        sp::encode_state(sp::kIdReset, iteration_index_, q0_rad.data(), qdot0_rad_s.data(), n, p, 0);
    if (bus_.send(f, deadline()) != BusResult::kOk) return Code::kHalWriteFailed;
    ++counters_.frames_sent;
  }
  if (const Code c = wait_state(0); !ok(c)) return c;
  safe_stopped_ = false;
  prepared_ = true;
  return Code::kOk;
}

Code SimCanHal::read_state(Tick k, JointState& out) {
  if (!prepared_) return Code::kConfigState;
  if (!have_state_ || have_tick_ != static_cast<std::uint32_t>(k)) {
    if (const Code c = wait_state(static_cast<std::uint32_t>(k)); !ok(c)) return c;
  }
  const int n = cfg_.joints;
  out.q_rad.resize(n);
  out.qdot_rad_s.resize(n);
  for (int i = 0; i < n; ++i) {
    out.q_rad(i) = q_[i];
    out.qdot_rad_s(i) = v_[i];
  }
  out.sample_tick = static_cast<Tick>(have_tick_);
  return Code::kOk;
}

Code SimCanHal::write_torque(Tick k, const JointVector& torque_Nm) {
  if (!prepared_) return Code::kConfigState;
  if (safe_stopped_) return Code::kHalSafeStopped;
  const int n = cfg_.joints;
  if (torque_Nm.size() != n) return Code::kConfigJointCount;
  for (int i = 0; i < n; ++i) tau_[i] = torque_Nm(i);
  if (bus_.send(sp::encode_torque(static_cast<std::uint32_t>(k), tau_, n), deadline()) !=
      BusResult::kOk) {
    return Code::kHalWriteFailed;
  }
  ++counters_.frames_sent;
  have_state_ = false;  // the state of k + 1 is on its way
  return Code::kOk;
}

Code SimCanHal::request_safe_stop(const FaultDetail& why) {
  (void)why;
  safe_stopped_ = true;
  // Best effort and bounded: a dead plant must not block the stop path.
  if (bus_.send(sp::encode_hold(), deadline()) != BusResult::kOk) return Code::kHalWriteFailed;
  ++counters_.frames_sent;
  sp::Ack a{};
  return wait_ack(static_cast<std::uint8_t>(sp::kIdHold & 0xFFu), a);
}

Code SimCanHal::query_plant(sp::Ack& out) {
  if (bus_.send(sp::encode_query(), deadline()) != BusResult::kOk) return Code::kHalWriteFailed;
  ++counters_.frames_sent;
  return wait_ack(static_cast<std::uint8_t>(sp::kIdQuery & 0xFFu), out);
}

Code SimCanHal::deactivate() {
  active_ = false;
  prepared_ = false;
  return Code::kOk;
}

}  // namespace aslpd::hal
