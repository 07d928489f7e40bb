// The virtual plant's protocol engine: one incoming frame in, the replies out.
// Its physics is slaved to the controller: one torque command advances the
// plant by exactly one period (lockstep), so a run over vcan is deterministic
// whatever the host speed. No sockets here: tools/aslpd/cmd_plant.cpp runs it
// on a CAN interface; tests drive it directly.
//
// Frames it does not expect are counted by reason and never acted on (see
// docs/sim-protocol.md): wrong length, unknown command or field, stale,
// duplicate or future tick, a torque set missing a joint (never completed
// from older values), per-tick commands before select + reset.
//
// Memory: the selected plant (made at select, not on the tick path) and the
// fixed reset buffers. Cost of a torque frame: decode, one plant step (RK4 x
// substeps), encode of the state reply; no allocation.
#pragma once

#include <cstdint>
#include <memory>

#include "aslpd/hal/can_frame.hpp"
#include "aslpd/sim/plant.hpp"
#include "aslpd/sim/sim_protocol.hpp"

namespace aslpd::sim {

struct PlantServerCounters {
  std::uint32_t rejected_length = 0;
  std::uint32_t rejected_unknown = 0;
  std::uint32_t rejected_stale = 0;
  std::uint32_t rejected_joints = 0;
  std::uint32_t rejected_not_selected = 0;
  std::uint32_t foreign = 0;  // ids outside the protocol range (if the filter let them in)
  std::uint32_t ticks_stepped = 0;
  std::uint32_t resets = 0;
  std::uint32_t holds = 0;
  std::uint32_t selects_refused = 0;  // select disagreeing with the process's pins
  std::uint32_t rejected_total() const {
    return rejected_length + rejected_unknown + rejected_stale + rejected_joints +
           rejected_not_selected;
  }
};

class PlantServer {
 public:
  static constexpr int kMaxReplies = simproto::kMaxJoints / simproto::kJointsPerStateFrame + 2;

  PlantServer();
  ~PlantServer();
  PlantServer(const PlantServer&) = delete;
  PlantServer& operator=(const PlantServer&) = delete;

  // Handles one frame; writes the replies to send (in order) into out and
  // returns how many (0..kMaxReplies).
  int handle(const hal::CanFrame& in, hal::CanFrame* out);

  // Pins set from the plant process's command line: a select that asks for
  // another robot or disturbance level is refused (ack status 2) and counted,
  // so a controller configured for the wrong plant never runs against it.
  void pin_robot(simproto::Robot robot) { pinned_robot_ = static_cast<int>(robot); }
  void pin_disturbance(double a) { pinned_disturbance_ = a; pin_a_ = true; }

  const PlantServerCounters& counters() const { return counters_; }
  bool selected() const { return plant_ != nullptr; }
  bool held() const { return held_; }
  std::uint32_t expected_tick() const { return expected_tick_; }

 private:
  int on_select(const hal::CanFrame& in, hal::CanFrame* out);
  int on_reset(const hal::CanFrame& in, hal::CanFrame* out);
  int on_torque(const hal::CanFrame& in, hal::CanFrame* out);
  int on_hold(hal::CanFrame* out);
  int ack(std::uint32_t command_id, std::uint8_t status, hal::CanFrame* out) const;
  int state_reply(std::uint32_t tick, hal::CanFrame* out);
  void count(simproto::Reject r);

  std::unique_ptr<Plant> plant_;
  int pinned_robot_ = 0;
  bool pin_a_ = false;
  double pinned_disturbance_ = 0.0;
  int dof_ = 0;
  double period_s_ = 0.0;
  bool ready_ = false;  // reset done since select
  bool held_ = false;
  std::uint32_t expected_tick_ = 0;
  // Multi-part reset assembly: which parts of which iteration have arrived.
  std::uint32_t reset_index_ = 0;
  unsigned reset_parts_seen_ = 0;
  double reset_q_[simproto::kMaxJoints]{};
  double reset_v_[simproto::kMaxJoints]{};
  double q_[simproto::kMaxJoints]{};
  double v_[simproto::kMaxJoints]{};
  double tau_[simproto::kMaxJoints]{};
  PlantServerCounters counters_{};
};

}  // namespace aslpd::sim
