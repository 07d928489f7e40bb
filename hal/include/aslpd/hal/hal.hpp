// The hardware abstraction layer the tick executive talks to. One interface,
// one folder per backend (inprocess/, posix/ clock, and the CAN backends).
// A lifecycle in the ros2_control style: configure -> activate ->
// (prepare_iteration -> read_state/write_torque per tick)* -> deactivate,
// with request_safe_stop() as the error path from any state.
// Rules for every backend: no exceptions; read_state/write_torque never
// allocate and never block beyond the backend's stated deadline.
#pragma once

#include <cstdint>

#include "aslpd/hal/fault.hpp"
#include "aslpd/types.hpp"

namespace aslpd::hal {

// Joint feedback with its provenance: the tick whose sample it is. A backend
// that did not refresh the state for the requested tick reports it by
// sample_tick != the requested tick (ODrive style: stale reads as missing).
struct JointState {
  JointVector q_rad;
  JointVector qdot_rad_s;
  Tick sample_tick = -1;
};

class Hal {
 public:
  Hal() = default;
  Hal(const Hal&) = delete;
  Hal& operator=(const Hal&) = delete;
  virtual ~Hal() = default;

  virtual int joints() const = 0;
  // Period of one tick, seconds; the backend's plant/drives run at it.
  virtual Code configure(double period_s) = 0;
  virtual Code activate() = 0;
  // Bring the plant to the iteration's initial state (A2). A simulated plant
  // is reset; a real arm is driven back and settles.
  virtual Code prepare_iteration(const JointVector& q0_rad, const JointVector& qdot0_rad_s) = 0;
  // State sampled at tick k (time k * period).
  virtual Code read_state(Tick k, JointState& out) = 0;
  // Torque computed from the state of tick k. The backend applies it as its
  // hardware does (zero-order hold from t_k, or one period later on drives).
  virtual Code write_torque(Tick k, const JointVector& torque_Nm) = 0;
  // Puts the plant in the backend's safe state: never plain zero torque
  // (a vertical arm falls): a brake/hold or reset for a simulated plant, the
  // configured quick stop and brake on drives. Idempotent.
  virtual Code request_safe_stop(const FaultDetail& why) = 0;
  virtual Code deactivate() = 0;
  // Between iterations (after the last write_torque of one, before the next
  // prepare_iteration): keep the actuators' cycle going off the loop thread. A CiA 402
  // backend keeps SYNC + holding RPDOs on the period grid (its drives expect SYNC without
  // gaps); prepare_iteration, request_safe_stop and deactivate take the bus back. Opt-in:
  // a backend without such a cycle does nothing.
  virtual Code hold() { return Code::kOk; }
  // A backend holding a cycle grid (hold()): the first grid slot at or after now_ns, so a
  // paced executive can put its first deadline on the grid the actuators already follow;
  // 0: no grid, the executive picks its own. Same clock as the backend's (CLOCK_MONOTONIC).
  virtual std::int64_t next_cycle_ns(std::int64_t now_ns) {
    (void)now_ns;
    return 0;
  }
};

}  // namespace aslpd::hal
