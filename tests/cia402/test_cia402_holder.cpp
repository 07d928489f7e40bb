// The holder (issue 20, master/holder.hpp): hold() hands the bus to a thread that keeps SYNC
// + holding RPDOs on the period grid between iterations; prepare_iteration takes it back. The
// virtual drives in memory behind a guard that counts every call into the bus and who made
// it: never two threads at once, the holder's frames one contiguous block in SYNC, RPDO
// order, none after the take-back.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <functional>
#include <cstdio>
#include <thread>
#include <vector>

#include "aslpd/cia402/cia402_hal.hpp"
#include "rig.hpp"
#include "serial_arm_gravity.hpp"

namespace aslpd::cia402 {
namespace {

using Rig = testing::Cia402Rig;
using testing::text;

constexpr std::int64_t kPeriodNs = 1'000'000;
constexpr std::uint32_t kSync = 0x080;

struct Sent {
  std::uint32_t id;
  std::thread::id by;
  std::int64_t at_ns;
};

// Forwards to the Loopback; counts calls that overlap (two threads in the bus at once).
class GuardedBus final : public hal::CanBus {
 public:
  explicit GuardedBus(hal::CanBus& inner) : inner_(inner) {}
  hal::BusResult send(const hal::CanFrame& f, std::int64_t deadline_ns) override {
    enter();
    const std::int64_t at = inner_.now_ns();
    const hal::BusResult r = inner_.send(f, deadline_ns);
    sent.push_back(Sent{f.id, std::this_thread::get_id(), at});
    if (f.id == kSync) {
      last_sync_ns.store(at);
      syncs.fetch_add(1);
    }
    leave();
    return r;
  }
  hal::BusResult receive(hal::CanFrame& f, std::int64_t deadline_ns) override {
    enter();
    const hal::BusResult r = inner_.receive(f, deadline_ns);
    leave();
    // The simulated clock jumps to a deadline at once: a wait of the holder would take no
    // wall time, and a loaded host could let it run for simulated minutes (the arm drifting
    // off its quantised holding torque) before the test thread looks. 20 us of wall time per
    // wait keeps it near the test's pace; the simulated results are the same.
    if (r == hal::BusResult::kTimeout && std::this_thread::get_id() != owner_) {
      std::this_thread::sleep_for(std::chrono::microseconds(20));
    }
    return r;
  }
  std::int64_t now_ns() override {
    enter();
    const std::int64_t t = inner_.now_ns();
    leave();
    return t;
  }
  std::vector<Sent> sent;  // written by whoever holds the bus, read after the take-back
  std::atomic<int> overlaps{0};
  std::atomic<std::uint64_t> syncs{0};
  std::atomic<std::int64_t> last_sync_ns{0};

 private:
  void enter() {
    if (in_.fetch_add(1) != 0) overlaps.fetch_add(1);
  }
  void leave() { in_.fetch_sub(1); }
  hal::CanBus& inner_;
  std::atomic<int> in_{0};
  const std::thread::id owner_ = std::this_thread::get_id();  // the test's thread
};

JointVector vec(double a, double b) {
  JointVector v(2);
  v << a, b;
  return v;
}

bool wait_for(const std::function<bool()>& done) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (!done()) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  return true;
}

TEST(Cia402Holder, SyncsGoOnAtThePeriodWhileHeldAndStopWhenPrepareTakesTheBusBack) {
  Rig r;
  r.cfg.lockstep_tpdo_wait = false;  // the real-time cycle (paper_cia402_config is lockstep)
  // Gravity held to 0.1 N m (one 0x6071 step): the arm drifts a little over the held seconds.
  r.cfg.drive[0].max_position_step_rad = r.cfg.drive[1].max_position_step_rad = 0.5;
  GuardedBus bus(*r.bus);
  const tools::SerialArmGravity gravity;
  Cia402Hal hal(bus, r.cfg);
  hal.set_gravity_model(&gravity);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  ASSERT_EQ(hal.activate(), Code::kOk) << text(hal.fault());
  ASSERT_EQ(hal.prepare_iteration(vec(0.0, 1.0), vec(0.0, 0.0)), Code::kOk) << text(hal.fault());
  EXPECT_EQ(hal.next_cycle_ns(0), 0);  // no held grid
  hal::JointState s{};
  JointVector g(2);
  for (Tick k = 0; k < 20; ++k) {
    ASSERT_EQ(hal.read_state(k, s), Code::kOk) << text(hal.fault());
    gravity.holding_torque(s.q_rad, g);
    ASSERT_EQ(hal.write_torque(k, g), Code::kOk) << text(hal.fault());
  }
  const std::size_t before = bus.sent.size();
  const std::uint64_t syncs0 = bus.syncs.load();
  const std::int64_t t_last = bus.last_sync_ns.load();  // SYNC 19
  ASSERT_EQ(hal.hold(), Code::kOk);
  const std::thread::id main = std::this_thread::get_id();
  ASSERT_TRUE(wait_for([&] { return bus.syncs.load() >= syncs0 + 300 || !hal.held(); }));
  ASSERT_TRUE(hal.held()) << "the holder stopped by itself";
  // While held: the next slot of the grid t_last + n period.
  const std::int64_t x = bus.last_sync_ns.load();
  const std::int64_t a = hal.next_cycle_ns(x);
  EXPECT_GT(a, x - kPeriodNs);
  EXPECT_LE(a, x + kPeriodNs);
  // On the grid of SYNC 19's stamp (the HAL's own stamp is a clock look or two earlier
  // than this bench's: 1 us each on the simulated clock).
  std::int64_t off = (a - t_last) % kPeriodNs;
  if (off > kPeriodNs / 2) off -= kPeriodNs;
  EXPECT_LE(std::abs(off), 5'000) << "not on the grid";
  EXPECT_EQ(hal.next_cycle_ns(a + 1), a + kPeriodNs);
  // The tick path keeps off a held bus.
  EXPECT_EQ(hal.read_state(20, s), Code::kConfigState);
  EXPECT_EQ(hal.write_torque(19, g), Code::kConfigState);
  ASSERT_EQ(hal.prepare_iteration(vec(0.0, 1.0), vec(0.0, 0.0)), Code::kOk) << text(hal.fault());
  EXPECT_FALSE(hal.held());
  const std::uint64_t syncs1 = bus.syncs.load();
  const std::size_t after = bus.sent.size();
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(bus.syncs.load(), syncs1) << "a SYNC after the take-back";
  EXPECT_EQ(bus.sent.size(), after);
  EXPECT_NE(hal.next_cycle_ns(x), 0);  // until SYNC 0: the grid the drives last saw
  EXPECT_EQ(bus.overlaps.load(), 0) << "two threads in the bus at once";

  // The holder's frames: one block after hold(), then only the loop thread's.
  std::size_t i = before;
  while (i < bus.sent.size() && bus.sent[i].by != main) ++i;
  const std::size_t held_end = i;
  for (; i < bus.sent.size(); ++i) {
    EXPECT_EQ(bus.sent[i].by, main) << "holder frame after the take-back: " << i;
    EXPECT_NE(bus.sent[i].id, kSync) << "prepare_iteration sent a SYNC: " << i;
  }
  // Held cycles: SYNC, [heartbeat], RPDO node 1, RPDO node 2; SYNCs one period apart on the
  // grid (stamps within a few us of the slot).
  int held_syncs = 0;
  std::int64_t prev = t_last;
  int rpdos_since_sync = 2;
  for (std::size_t j = before; j < held_end; ++j) {
    const Sent& f = bus.sent[j];
    if (f.id == kSync) {
      EXPECT_EQ(rpdos_since_sync, 2) << "held cycle without both RPDOs before frame " << j;
      EXPECT_NEAR(static_cast<double>(f.at_ns - prev), static_cast<double>(kPeriodNs), 10'000.0) << j;
      prev = f.at_ns;
      ++held_syncs;
      rpdos_since_sync = 0;
    } else if (f.id == 0x201 || f.id == 0x202) {
      EXPECT_EQ(f.id, 0x201u + static_cast<std::uint32_t>(rpdos_since_sync)) << j;
      ++rpdos_since_sync;
    } else {
      EXPECT_EQ(f.id, 0x77Fu) << "the holder sent 0x" << std::hex << f.id;
      EXPECT_EQ(rpdos_since_sync, 0) << "heartbeat not right after the SYNC";
    }
  }
  EXPECT_EQ(rpdos_since_sync, 2) << "parked inside a cycle";
  EXPECT_GE(held_syncs, 300);
  EXPECT_EQ(static_cast<std::uint64_t>(held_syncs), hal.counters().held_cycles);
  std::printf("held: %d SYNCs at %.3f ms, then none after prepare_iteration\n", held_syncs,
              1e-6 * kPeriodNs);
  EXPECT_EQ(r.vd->state(0), sim::DriveState::kOperationEnabled);
  EXPECT_EQ(r.vd->state(1), sim::DriveState::kOperationEnabled);
  EXPECT_EQ(r.vd->counters().rpdo_timeouts, 0u);

  // The new iteration: SYNC 0 from read_state(0), the grid answer ends.
  ASSERT_EQ(hal.read_state(0, s), Code::kOk) << text(hal.fault());
  EXPECT_EQ(bus.syncs.load(), syncs1 + 1);
  EXPECT_EQ(hal.next_cycle_ns(x), 0);
}

// Held with nothing that holds the arm (zero torque, no gravity model): it falls, the holder
// stops it (safe stop on its own thread) and the next prepare_iteration reports it once.
TEST(Cia402Holder, ArmMovingWhileHeldIsASafeStop) {
  Rig r;
  r.cfg.lockstep_tpdo_wait = false;  // the real-time cycle (paper_cia402_config is lockstep)
  GuardedBus bus(*r.bus);
  Cia402Hal hal(bus, r.cfg);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  ASSERT_EQ(hal.activate(), Code::kOk) << text(hal.fault());
  ASSERT_EQ(hal.prepare_iteration(vec(0.0, 1.0), vec(0.0, 0.0)), Code::kOk);
  hal::JointState s{};
  for (Tick k = 0; k < 5; ++k) {
    ASSERT_EQ(hal.read_state(k, s), Code::kOk);
    ASSERT_EQ(hal.write_torque(k, vec(0.0, 0.0)), Code::kOk);
  }
  ASSERT_EQ(hal.hold(), Code::kOk);
  ASSERT_TRUE(wait_for([&] { return !hal.held(); }));
  EXPECT_EQ(bus.overlaps.load(), 0);
  EXPECT_EQ(hal.prepare_iteration(vec(0.0, 1.0), vec(0.0, 0.0)), Code::kHalDeviceFault);
  EXPECT_EQ(hal.fault().error, Error::kHoldMoved) << text(hal.fault());
  EXPECT_TRUE(hal.safe_stopped());
  EXPECT_GE(hal.counters().safe_stops, 1u);
  std::printf("%s after %llu held cycles\n", text(hal.fault()).c_str(),
              static_cast<unsigned long long>(hal.counters().held_cycles));
  EXPECT_NE(r.vd->state(0), sim::DriveState::kOperationEnabled);
  // Said once: the next iteration re-enables the drives.
  EXPECT_EQ(hal.prepare_iteration(vec(0.0, 1.0), vec(0.0, 0.0)), Code::kOk) << text(hal.fault());
  EXPECT_EQ(r.vd->state(0), sim::DriveState::kOperationEnabled);
}

// request_safe_stop and deactivate take the bus back too.
TEST(Cia402Holder, SafeStopAndDeactivateTakeTheBusBack) {
  Rig r;
  r.cfg.lockstep_tpdo_wait = false;  // the real-time cycle (paper_cia402_config is lockstep)
  r.cfg.drive[0].max_position_step_rad = r.cfg.drive[1].max_position_step_rad = 0.5;
  GuardedBus bus(*r.bus);
  const tools::SerialArmGravity gravity;
  Cia402Hal hal(bus, r.cfg);
  hal.set_gravity_model(&gravity);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  ASSERT_EQ(hal.activate(), Code::kOk);
  for (int round = 0; round < 2; ++round) {
    ASSERT_EQ(hal.prepare_iteration(vec(0.0, 1.0), vec(0.0, 0.0)), Code::kOk) << text(hal.fault());
    hal::JointState s{};
    JointVector g(2);
    ASSERT_EQ(hal.read_state(0, s), Code::kOk);
    gravity.holding_torque(s.q_rad, g);
    ASSERT_EQ(hal.write_torque(0, g), Code::kOk);
    const std::uint64_t syncs0 = bus.syncs.load();
    ASSERT_EQ(hal.hold(), Code::kOk);
    ASSERT_TRUE(wait_for([&] { return bus.syncs.load() >= syncs0 + 20; }));
    if (round == 0) {
      EXPECT_EQ(hal.request_safe_stop(FaultDetail{}), Code::kOk);
      EXPECT_TRUE(hal.safe_stopped());
    } else {
      EXPECT_EQ(hal.deactivate(), Code::kOk);
    }
    EXPECT_FALSE(hal.held());
  }
  EXPECT_EQ(bus.overlaps.load(), 0);
}

}  // namespace
}  // namespace aslpd::cia402
