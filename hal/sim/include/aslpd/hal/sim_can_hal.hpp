// The sim backend: the HAL over the sim protocol (docs/sim-protocol.md) to a
// virtual plant process on a CAN interface (vcan0 in the tests).
//  - configure(): select the robot, disturbance, period and sub-steps; the
//    plant acknowledges with its joint count (must equal joints()).
//  - prepare_iteration(): reset the plant to (q0, q0'); it answers with the
//    state of tick 0.
//  - write_torque(k): one torque frame; the plant steps exactly one period and
//    answers with the state of tick k + 1 (lockstep, zero-order hold).
//  - read_state(k): waits for the state of tick k until reply_timeout_s;
//    stale or duplicate ticks and malformed frames are counted and ignored;
//    no reply in time -> kHalTimeout (the executive then requests the safe stop).
//  - request_safe_stop(): the plant's brake (hold), never zero torque.
// Memory: fixed buffers in the object. Cost per tick: one send, one to
// ceil(n / 7) receives (+ poll while waiting); no allocation.
#pragma once

#include <cstdint>

#include "aslpd/hal/can_bus.hpp"
#include "aslpd/hal/hal.hpp"
#include "aslpd/sim/sim_protocol.hpp"

namespace aslpd::hal {

struct SimCanConfig {
  int joints = 2;
  simproto::Robot robot = simproto::Robot::kSerialArm;
  double disturbance = 1.0;
  int substeps = 1;
  double reply_timeout_s = 0.5;  // per reply; generous for software-emulated VMs
};

struct SimCanCounters {
  std::uint64_t frames_sent = 0;
  std::uint64_t states_received = 0;
  std::uint64_t rejected_stale = 0;     // state of another tick (late or duplicate)
  std::uint64_t rejected_malformed = 0; // wrong length, joint count or non-finite
  std::uint64_t unexpected = 0;         // acks or frames we did not ask for
  std::uint64_t timeouts = 0;
};

class SimCanHal final : public Hal {
 public:
  // `bus`: the CAN seam (socketcan::SocketCanBus with sim_socket_options(kController) on
  // a real interface; tests connect a PlantServer in memory).
  SimCanHal(CanBus& bus, const SimCanConfig& cfg);

  int joints() const override { return cfg_.joints; }
  Code configure(double period_s) override;
  Code activate() override;
  Code prepare_iteration(const JointVector& q0_rad, const JointVector& qdot0_rad_s) override;
  Code read_state(Tick k, JointState& out) override;
  Code write_torque(Tick k, const JointVector& torque_Nm) override;
  Code request_safe_stop(const FaultDetail& why) override;
  Code deactivate() override;

  // Asks the plant for its rejection counters (between iterations or after a run).
  Code query_plant(simproto::Ack& out);
  const SimCanCounters& counters() const { return counters_; }
  bool safe_stopped() const { return safe_stopped_; }

 private:
  Code wait_ack(std::uint8_t command, simproto::Ack& out);
  Code wait_state(std::uint32_t tick);
  std::int64_t deadline() { return bus_.now_ns() + timeout_ns_; }

  CanBus& bus_;
  SimCanConfig cfg_;
  std::int64_t timeout_ns_ = 0;
  bool configured_ = false;
  bool active_ = false;
  bool prepared_ = false;
  bool safe_stopped_ = false;
  std::uint32_t iteration_index_ = 0;
  std::uint32_t have_tick_ = 0;
  bool have_state_ = false;
  double q_[simproto::kMaxJoints]{};
  double v_[simproto::kMaxJoints]{};
  double tau_[simproto::kMaxJoints]{};
  CanFrame rx_{};
  SimCanCounters counters_{};
};

}  // namespace aslpd::hal
