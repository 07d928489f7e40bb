#include "aslpd/sim/plant_server.hpp"

#include <cmath>
#include <span>

#include "aslpd/sim/fivebar.hpp"
#include "aslpd/sim/serial_arm.hpp"

namespace aslpd::sim {

namespace sp = simproto;

namespace {
std::size_t usize(int n) { return static_cast<std::size_t>(n); }
}  // namespace

PlantServer::PlantServer() = default;
PlantServer::~PlantServer() = default;

void PlantServer::count(sp::Reject r) {
  switch (r) {
    case sp::Reject::kNone: break;
    case sp::Reject::kLength: ++counters_.rejected_length; break;
    case sp::Reject::kUnknown: ++counters_.rejected_unknown; break;
    case sp::Reject::kStale: ++counters_.rejected_stale; break;
    case sp::Reject::kJointCount: ++counters_.rejected_joints; break;
    case sp::Reject::kNotSelected: ++counters_.rejected_not_selected; break;
  }
}

int PlantServer::ack(std::uint32_t command_id, std::uint8_t status, hal::CanFrame* out) const {
  sp::Ack a{};
  a.command = static_cast<std::uint8_t>(command_id & 0xFFu);
  a.status = status;
  a.joints = dof_;
  a.rejected_length = counters_.rejected_length;
  a.rejected_unknown = counters_.rejected_unknown;
  a.rejected_stale = counters_.rejected_stale;
  a.rejected_joints = counters_.rejected_joints;
  a.rejected_not_selected = counters_.rejected_not_selected;
  a.ticks_stepped = counters_.ticks_stepped;
  out[0] = sp::encode_ack(a);
  return 1;
}

int PlantServer::state_reply(std::uint32_t tick, hal::CanFrame* out) {
  plant_->state(std::span<double>(q_, usize(dof_)), std::span<double>(v_, usize(dof_)));
  const int parts = sp::state_parts(dof_);
  const std::uint16_t flags = held_ ? sp::kStateFlagHeld : 0;
  for (int p = 0; p < parts; ++p) out[p] = sp::encode_state(sp::kIdState, tick, q_, v_, dof_, p, flags);
  return parts;
}

int PlantServer::on_select(const hal::CanFrame& in, hal::CanFrame* out) {
  sp::Select s{};
  if (const sp::Reject r = sp::decode_select(in, s); r != sp::Reject::kNone) {
    count(r);
    return ack(sp::kIdSelect, 1, out);
  }
  if ((pinned_robot_ != 0 && static_cast<int>(s.robot) != pinned_robot_) ||
      (pin_a_ && std::fabs(s.disturbance - pinned_disturbance_) > 1e-6 * (1.0 + std::fabs(pinned_disturbance_)))) {
    ++counters_.selects_refused;
    plant_.reset();
    dof_ = 0;
    ready_ = false;
    return ack(sp::kIdSelect, 2, out);
  }
  if (s.robot == sp::Robot::kSerialArm) {
    SerialArmParams p{};
    p.disturbance_scale = s.disturbance;
    plant_ = std::make_unique<SerialArmPlant>(p, s.substeps);
  } else {
    plant_ = std::make_unique<FiveBarPlant>(FiveBarParams{}, s.substeps);
  }
  dof_ = plant_->dof();
  period_s_ = s.period_s;
  ready_ = false;
  held_ = false;
  reset_parts_seen_ = 0;
  return ack(sp::kIdSelect, 0, out);
}

int PlantServer::on_reset(const hal::CanFrame& in, hal::CanFrame* out) {
  if (plant_ == nullptr) {
    count(sp::Reject::kNotSelected);
    return 0;
  }
  sp::StateHeader h{};
  double q[sp::kMaxJoints];
  double v[sp::kMaxJoints];
  if (const sp::Reject r = sp::decode_state(in, dof_, h, q, v); r != sp::Reject::kNone) {
    count(r);
    return 0;
  }
  if (h.index != reset_index_ || reset_parts_seen_ == 0) {
    reset_index_ = h.index;  // a new reset starts the assembly over
    reset_parts_seen_ = 0;
  }
  const int first = h.part * sp::kJointsPerStateFrame;
  const int last = first + sp::kJointsPerStateFrame < dof_ ? first + sp::kJointsPerStateFrame : dof_;
  for (int i = first; i < last; ++i) {
    reset_q_[i] = q[i];
    reset_v_[i] = v[i];
  }
  reset_parts_seen_ |= 1u << h.part;
  const unsigned all = (1u << sp::state_parts(dof_)) - 1u;
  if (reset_parts_seen_ != all) return 0;
  reset_parts_seen_ = 0;
  plant_->reset(std::span<const double>(reset_q_, usize(dof_)),
                std::span<const double>(reset_v_, usize(dof_)), 0.0);
  ++counters_.resets;
  ready_ = true;
  held_ = false;
  expected_tick_ = 0;
  return state_reply(0, out);
}

int PlantServer::on_torque(const hal::CanFrame& in, hal::CanFrame* out) {
  if (plant_ == nullptr || !ready_ || held_) {
    count(sp::Reject::kNotSelected);
    return 0;
  }
  std::uint32_t tick = 0;
  if (const sp::Reject r = sp::decode_torque(in, dof_, tick, tau_); r != sp::Reject::kNone) {
    count(r);
    return 0;
  }
  if (tick != expected_tick_) {  // late, duplicate or from the future: never stepped on
    count(sp::Reject::kStale);
    return 0;
  }
  plant_->step(std::span<const double>(tau_, usize(dof_)), period_s_);
  ++counters_.ticks_stepped;
  ++expected_tick_;
  return state_reply(expected_tick_, out);
}

int PlantServer::on_hold(hal::CanFrame* out) {
  if (plant_ == nullptr) {
    count(sp::Reject::kNotSelected);
    return ack(sp::kIdHold, 1, out);
  }
  // Modelled brake: hold position, zero velocity; torque refused until reset.
  plant_->state(std::span<double>(q_, usize(dof_)), std::span<double>(v_, usize(dof_)));
  for (int i = 0; i < dof_; ++i) v_[i] = 0.0;
  plant_->reset(std::span<const double>(q_, usize(dof_)), std::span<const double>(v_, usize(dof_)),
                plant_->time_s());
  held_ = true;
  ++counters_.holds;
  return ack(sp::kIdHold, 0, out);
}

int PlantServer::handle(const hal::CanFrame& in, hal::CanFrame* out) {
  if (in.id < sp::kIdFirst || in.id > sp::kIdLast) {
    ++counters_.foreign;
    return 0;
  }
  if (in.len > sp::kMaxLen) {
    count(sp::Reject::kLength);
    return 0;
  }
  switch (in.id) {
    case sp::kIdTorque: return on_torque(in, out);
    case sp::kIdReset: return on_reset(in, out);
    case sp::kIdSelect: return on_select(in, out);
    case sp::kIdHold: return in.len == 0 ? on_hold(out) : (count(sp::Reject::kLength), 0);
    case sp::kIdQuery: return in.len == 0 ? ack(sp::kIdQuery, 0, out) : (count(sp::Reject::kLength), 0);
    default: count(sp::Reject::kUnknown); return 0;  // incl. state/ack ids sent *to* the plant
  }
}

}  // namespace aslpd::sim
