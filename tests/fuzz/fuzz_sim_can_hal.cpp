// Fuzz target: the controller side of the sim protocol, SimCanHal (hal/sim),
// through an in-memory hal::CanBus. The input is one stream read in the order the
// HAL consumes it: an operation byte (configure, activate, prepare, read,
// write, safe stop, query, deactivate) and, whenever the HAL receives, a
// selector byte: deliver the real reply of a PlantServer behind the bus (so
// runs get deep), a fuzzed frame from the input (another node, garbage,
// replays), a timeout or an I/O error. Invariants: read_state() that returns
// kOk gives the tick asked for and finite values for every joint.
#include <cmath>
#include <deque>

#include "aslpd/hal/sim_can_hal.hpp"
#include "aslpd/sim/plant_server.hpp"
#include "fuzz_common.hpp"

namespace {

namespace sp = aslpd::simproto;
using aslpd::hal::BusResult;

class FuzzIo final : public aslpd::hal::CanBus {
 public:
  explicit FuzzIo(aslpd::fuzz::Bytes& in) : in_(in) {}
  BusResult send(const aslpd::hal::CanFrame& f, std::int64_t) override {
    ASLPD_FUZZ_CHECK(f.len <= sp::kMaxLen && sp::fd_length(f.len) == f.len);
    aslpd::hal::CanFrame out[aslpd::sim::PlantServer::kMaxReplies];
    const int n = plant_.handle(f, out);
    for (int i = 0; i < n; ++i) replies_.push_back(out[i]);
    return BusResult::kOk;
  }
  BusResult receive(aslpd::hal::CanFrame& f, std::int64_t deadline_ns) override {
    now_ += 1000;
    if (in_.done() || now_ >= deadline_ns) return BusResult::kTimeout;
    const std::uint8_t sel = in_.u8();
    if (sel < 0xA0u && !replies_.empty()) {
      f = replies_.front();
      replies_.pop_front();
      return BusResult::kOk;
    }
    if (sel == 0xFEu) return BusResult::kTimeout;
    if (sel == 0xFFu) return BusResult::kError;
    if (sel == 0xFDu && !replies_.empty()) {  // a replay of the last reply
      f = replies_.back();
      return BusResult::kOk;
    }
    f = aslpd::fuzz::read_frame(in_);
    return BusResult::kOk;
  }
  std::int64_t now_ns() override { return now_; }

 private:
  aslpd::fuzz::Bytes& in_;
  aslpd::sim::PlantServer plant_;
  std::deque<aslpd::hal::CanFrame> replies_;
  std::int64_t now_ = 0;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  aslpd::fuzz::Bytes in(data, size);
  const std::uint8_t setup = in.u8();
  aslpd::hal::SimCanConfig cfg{};
  cfg.joints = (setup & 0x0Fu) == 0 ? 2 : (setup & 0x0Fu);  // 1..15: > 12 must be refused
  cfg.robot = (setup & 0x10u) != 0 ? sp::Robot::kFiveBar : sp::Robot::kSerialArm;
  cfg.substeps = 1;
  cfg.reply_timeout_s = 0.001;  // 1 ms of the fake clock: a few hundred receives per wait
  FuzzIo io(in);
  aslpd::hal::SimCanHal hal(io, cfg);
  aslpd::JointVector q0;
  aslpd::JointVector v0;
  const int n = cfg.joints <= aslpd::kMaxJoints ? cfg.joints : aslpd::kMaxJoints;
  q0.resize(n);
  v0.resize(n);
  for (int i = 0; i < n; ++i) {
    q0(i) = 0.1 * i;
    v0(i) = 0.0;
  }
  aslpd::JointVector tau;
  tau.resize(n);
  for (int i = 0; i < n; ++i) tau(i) = 1.0;
  aslpd::Tick k = 0;
  int ops = 0;
  while (!in.done() && ops++ < 256) {
    switch (in.u8() % 8u) {
      case 0: (void)hal.configure(1.0 / 4000.0); break;
      case 1: (void)hal.activate(); break;
      case 2:
        if (aslpd::ok(hal.prepare_iteration(q0, v0))) k = 0;
        break;
      case 3: {
        aslpd::hal::JointState s{};
        if (aslpd::ok(hal.read_state(k, s))) {
          ASLPD_FUZZ_CHECK(s.sample_tick == k);
          ASLPD_FUZZ_CHECK(s.q_rad.size() == cfg.joints && s.qdot_rad_s.size() == cfg.joints);
          for (int i = 0; i < s.q_rad.size(); ++i) {
            ASLPD_FUZZ_CHECK(std::isfinite(s.q_rad(i)) && std::isfinite(s.qdot_rad_s(i)));
          }
        }
        break;
      }
      case 4:
        if (aslpd::ok(hal.write_torque(k, tau))) ++k;
        break;
      case 5: (void)hal.request_safe_stop(aslpd::FaultDetail{}); break;
      case 6: {
        sp::Ack a{};
        (void)hal.query_plant(a);
        break;
      }
      default: (void)hal.deactivate(); break;
    }
  }
  return 0;
}
