// The master's cycle (issue 20, hal/cia402 master/cycle.hpp, master/holder.hpp) against the
// virtual drives in memory (Loopback, simulated clock): SYNC k at the start of read_state(k)
// and only RPDOs in write_torque; the heartbeat right after a SYNC; the TPDO window (a muted
// drive costs one window, stale_limit_cycles in a row are kTpdoTimeout, a late TPDO is
// dropped, never feedback for the next SYNC); the RPDO margin; the holder that keeps the SYNC
// grid between iterations and hands the bus back.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <thread>
#include <vector>

#include "aslpd/cia402/cia402_hal.hpp"
#include "rig.hpp"
#include "serial_arm_gravity.hpp"

namespace aslpd::cia402 {
namespace {

using Rig = testing::Cia402Rig;
using testing::text;

constexpr std::int64_t kPeriodNs = 1'000'000;  // 1 kHz
constexpr std::uint32_t kSync = 0x080, kHeartbeat = 0x77F, kRpdo1 = 0x201, kRpdo2 = 0x202;

JointVector vec(double a, double b) {
  JointVector v(2);
  v << a, b;
  return v;
}

void enable(Cia402Hal& hal) {
  ASSERT_EQ(hal.configure(1e-3), Code::kOk) << text(hal.fault());
  ASSERT_EQ(hal.activate(), Code::kOk) << text(hal.fault());
  ASSERT_EQ(hal.prepare_iteration(vec(0.0, 1.0), vec(0.0, 0.0)), Code::kOk) << text(hal.fault());
}

bool master_frame(const hal::CanFrame& f) {
  return f.id == kSync || f.id == kHeartbeat || f.id == kRpdo1 || f.id == kRpdo2 ||
         (f.id & 0x780u) == 0x600u || f.id == 0x000;
}

TEST(Cia402Cycle, TpdoWindowConfiguration) {
  Rig r;
  r.cfg.lockstep_tpdo_wait = false;  // the real-time cycle (paper_cia402_config is lockstep)
  Cia402Config c = r.cfg;
  c.tpdo_window_s = 1e-3;  // not below the period
  EXPECT_EQ(Cia402Hal(*r.bus, c).configure(1e-3), Code::kConfigLimitInvalid);
  c.tpdo_window_s = -1e-4;
  EXPECT_EQ(Cia402Hal(*r.bus, c).configure(1e-3), Code::kConfigLimitInvalid);
  c.tpdo_window_s = 0.9e-3;
  EXPECT_EQ(Cia402Hal(*r.bus, c).configure(1e-3), Code::kOk);
  c.tpdo_window_s = 0.0;
  c.stale_limit_cycles = 0;
  EXPECT_EQ(Cia402Hal(*r.bus, c).configure(1e-3), Code::kConfigLimitInvalid);
}

// prepare_iteration sends no SYNC, read_state(k) sends SYNC k first (then the heartbeat when
// due), write_torque(k) only the RPDOs; never a heartbeat between the RPDOs and the SYNC.
TEST(Cia402Cycle, SyncStartsTheCycleAndTheHeartbeatFollowsIt) {
  Rig r;
  r.cfg.lockstep_tpdo_wait = false;  // the real-time cycle (paper_cia402_config is lockstep)
  r.cfg.master_heartbeat_period_s = 0.005;  // one every 5 cycles
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  ASSERT_EQ(hal.activate(), Code::kOk);
  std::size_t mark = r.bus->log.size();
  ASSERT_EQ(hal.prepare_iteration(vec(0.0, 1.0), vec(0.0, 0.0)), Code::kOk);
  for (std::size_t i = mark; i < r.bus->log.size(); ++i) EXPECT_NE(r.bus->log[i].id, kSync) << i;
  hal::JointState s{};
  for (Tick k = 0; k < 100; ++k) {
    r.bus->advance(kPeriodNs);  // the paced loop's sleep to the deadline
    mark = r.bus->log.size();
    ASSERT_EQ(hal.read_state(k, s), Code::kOk) << text(hal.fault());
    ASSERT_EQ(s.sample_tick, k);
    ASSERT_LT(mark, r.bus->log.size());
    EXPECT_EQ(r.bus->log[mark].id, kSync) << "the cycle starts with its SYNC, tick " << k;
    mark = r.bus->log.size();
    ASSERT_EQ(hal.write_torque(k, vec(100.0, 12.0)), Code::kOk) << text(hal.fault());
    for (std::size_t i = mark; i < r.bus->log.size(); ++i) {
      const std::uint32_t id = r.bus->log[i].id;
      EXPECT_TRUE(id == kRpdo1 || id == kRpdo2) << "write_torque sent 0x" << std::hex << id;
    }
  }
  int heartbeats = 0;
  std::uint32_t last = 0;  // the master's previous frame
  for (const hal::CanFrame& f : r.bus->log) {
    if (!master_frame(f)) continue;
    if (f.id == kHeartbeat && last != 0) {
      ++heartbeats;
      EXPECT_NE(last, kRpdo2) << "heartbeat between the RPDOs and the SYNC";
      EXPECT_NE(last, kRpdo1) << "heartbeat between the RPDOs and the SYNC";
    }
    last = f.id;
  }
  EXPECT_GE(heartbeats, 15);
  std::printf("heartbeats during the 100 cycles' log: %d, each right after a SYNC\n", heartbeats);
}

// Node 2 silent from SYNC 20: read_state(20) hands back tick 19 within one window (bus time),
// not after tpdo_timeout_s; three stale cycles in a row are the fault, then nothing more.
TEST(Cia402Cycle, MutedTpdoCostsOneWindowAndTheStaleLimitIsAFault) {
  sim::FaultPlan f{};
  f.kind = sim::InjectedFault::kSilentTpdo;
  f.node = 2;
  f.at_step = 20;
  Rig r(f);
  r.cfg.lockstep_tpdo_wait = false;  // the real-time cycle (paper_cia402_config is lockstep)
  Cia402Hal hal(*r.bus, r.cfg);
  enable(hal);
  if (HasFatalFailure()) return;
  hal::JointState s{};
  for (Tick k = 0; k < 20; ++k) {
    ASSERT_EQ(hal.read_state(k, s), Code::kOk) << text(hal.fault());
    ASSERT_EQ(hal.write_torque(k, vec(100.0, 12.0)), Code::kOk) << text(hal.fault());
  }
  const std::int64_t t0 = r.bus->now_ns();
  const auto w0 = std::chrono::steady_clock::now();
  ASSERT_EQ(hal.read_state(20, s), Code::kOk) << text(hal.fault());
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
  const std::int64_t cost_ns = r.bus->now_ns() - t0;
  EXPECT_EQ(s.sample_tick, 19);  // stale: the executive refuses it (kStaleFeedback)
  EXPECT_LE(cost_ns, kPeriodNs / 2 + 50'000) << "a muted TPDO must cost one window";
  std::printf("muted TPDO: read_state returned stale after %.3f ms of bus time (window %.3f ms, "
              "tpdo_timeout_s %.0f ms), %.3f ms wall\n",
              1e-6 * static_cast<double>(cost_ns), 1e-6 * kPeriodNs / 2, 1e3 * r.cfg.tpdo_timeout_s,
              1e3 * wall_s);
  EXPECT_EQ(hal.counters().stale_cycles, 1u);
  EXPECT_EQ(hal.counters().tpdo_late, 1u);
  // The stale tick's command is accepted: it is the executive's held previous command under
  // task.stale_policy: hold (under stop, the default, the executive never sends one); the
  // limit of stale cycles in a row is the HAL's own (StaleLimit... below).
  EXPECT_EQ(hal.write_torque(20, vec(100.0, 12.0)), Code::kOk) << text(hal.fault());
  EXPECT_EQ(hal.fault().error, Error::kNone);
}

TEST(Cia402Cycle, StaleLimitConsecutiveCyclesAreATpdoTimeout) {
  sim::FaultPlan f{};
  f.kind = sim::InjectedFault::kSilentTpdo;
  f.node = 2;
  f.at_step = 20;
  Rig r(f);
  r.cfg.lockstep_tpdo_wait = false;  // the real-time cycle (paper_cia402_config is lockstep)
  Cia402Hal hal(*r.bus, r.cfg);
  enable(hal);
  if (HasFatalFailure()) return;
  hal::JointState s{};
  for (Tick k = 0; k < 20; ++k) {
    ASSERT_EQ(hal.read_state(k, s), Code::kOk) << text(hal.fault());
    ASSERT_EQ(hal.write_torque(k, vec(100.0, 12.0)), Code::kOk) << text(hal.fault());
  }
  const std::int64_t t0 = r.bus->now_ns();
  ASSERT_EQ(hal.read_state(20, s), Code::kOk);
  EXPECT_EQ(s.sample_tick, 19);
  ASSERT_EQ(hal.read_state(21, s), Code::kOk);  // the grid goes on: SYNC 21
  EXPECT_EQ(s.sample_tick, 19);
  EXPECT_EQ(hal.read_state(22, s), Code::kHalTimeout);  // the third in a row (stale_limit_cycles 3)
  const std::int64_t cost_ns = r.bus->now_ns() - t0;
  EXPECT_EQ(text(hal.fault()), "drive 2 (node 2, joint 2): TPDO of this SYNC missing at tick 22");
  EXPECT_LE(cost_ns, 3 * kPeriodNs);
  std::printf("3 stale cycles to kTpdoTimeout: %.3f ms of bus time (before: one timeout, %.0f ms)\n",
              1e-6 * static_cast<double>(cost_ns), 1e3 * r.cfg.tpdo_timeout_s);
  EXPECT_EQ(hal.counters().stale_cycles, 3u);
  EXPECT_EQ(hal.counters().tpdo_late, 3u);
  // Refused from here until the next prepare_iteration.
  const std::size_t before = r.bus->log.size();
  EXPECT_EQ(hal.read_state(23, s), Code::kHalTimeout);
  EXPECT_EQ(hal.write_torque(22, vec(100.0, 12.0)), Code::kHalTimeout);
  for (std::size_t i = before; i < r.bus->log.size(); ++i) {
    EXPECT_FALSE(master_frame(r.bus->log[i])) << "a frame after the stale-limit fault: " << i;
  }
}

// Node 2's TPDO of SYNC 30 held back past its window and delivered before SYNC 31: counted
// late and dropped, never taken for SYNC 31's (which then would read as a duplicate).
// task.stale_policy: hold on drives: after a stale cycle the executive sends the previous
// command for it (write_torque on the stale tick), and the next complete sample's plausible
// step is taken over the periods since the last one. Node 2's TPDO of SYNC 30 is lost; the
// step limit is set between one and two periods of the arm's motion (measured in a first,
// undisturbed run of the same deterministic rig).
TEST(Cia402Cycle, StaleHoldSendsTheCommandAndTheNextStepIsJudgedOverTwoPeriods) {
  const JointVector cmd = vec(100.0, 12.0);
  double step1_rad = 0.0, step2_rad = 0.0;  // joint 2: max one-period step, step 29 -> 31
  {
    Rig r;
    r.cfg.lockstep_tpdo_wait = false;
    Cia402Hal hal(*r.bus, r.cfg);
    enable(hal);
    if (HasFatalFailure()) return;
    hal::JointState s{};
    double q[33]{};
    for (Tick k = 0; k < 33; ++k) {
      ASSERT_EQ(hal.read_state(k, s), Code::kOk) << text(hal.fault());
      q[k] = s.q_rad(1);
      ASSERT_EQ(hal.write_torque(k, cmd), Code::kOk) << text(hal.fault());
      if (k >= 20) step1_rad = std::fmax(step1_rad, std::fabs(q[k] - q[k - 1]));
    }
    step2_rad = std::fabs(q[31] - q[29]);
  }
  ASSERT_GT(step1_rad, 0.0);
  ASSERT_GT(step2_rad, 1.5 * step1_rad) << "the arm must move for the limit to matter";
  Rig r;
  r.cfg.lockstep_tpdo_wait = false;
  r.cfg.drive[1].max_position_step_rad = 1.5 * step1_rad;  // one period fits, two do not
  Cia402Hal hal(*r.bus, r.cfg);
  enable(hal);
  if (HasFatalFailure()) return;
  int tpdo2 = -1;
  r.bus->drop_from_drives = [&](const hal::CanFrame& f) { return f.id == 0x182 && ++tpdo2 == 30; };
  hal::JointState s{};
  for (Tick k = 0; k < 30; ++k) {
    ASSERT_EQ(hal.read_state(k, s), Code::kOk) << k << ": " << text(hal.fault());
    ASSERT_EQ(hal.write_torque(k, cmd), Code::kOk) << k << ": " << text(hal.fault());
  }
  ASSERT_EQ(hal.read_state(30, s), Code::kOk) << text(hal.fault());
  ASSERT_EQ(s.sample_tick, 29);  // stale
  std::size_t rpdos_before = 0;
  for (const hal::CanFrame& f : r.bus->log) rpdos_before += (f.id == kRpdo1 || f.id == kRpdo2) ? 1 : 0;
  ASSERT_EQ(hal.write_torque(30, cmd), Code::kOk) << "the stale tick's held command: " << text(hal.fault());
  std::size_t rpdos_after = 0;
  for (const hal::CanFrame& f : r.bus->log) rpdos_after += (f.id == kRpdo1 || f.id == kRpdo2) ? 1 : 0;
  EXPECT_EQ(rpdos_after - rpdos_before, 2u);
  ASSERT_EQ(hal.read_state(31, s), Code::kOk) << "two periods' step judged as one: " << text(hal.fault());
  EXPECT_EQ(s.sample_tick, 31);
  EXPECT_EQ(hal.counters().stale_cycles, 1u);
}

TEST(Cia402Cycle, LateTpdoIsCountedAndNotUsedForTheNextTick) {
  Rig r;
  r.cfg.lockstep_tpdo_wait = false;  // the real-time cycle (paper_cia402_config is lockstep)
  Cia402Hal hal(*r.bus, r.cfg);
  enable(hal);
  if (HasFatalFailure()) return;
  int tpdo2 = -1;  // node 2's TPDO1 of this iteration, from SYNC 0
  bool held = false;
  hal::CanFrame late{};
  r.bus->drop_from_drives = [&](const hal::CanFrame& f) {
    if (f.id != 0x182) return false;
    if (++tpdo2 == 30) {
      late = f;
      held = true;
      return true;
    }
    return false;
  };
  hal::JointState s{};
  for (Tick k = 0; k < 30; ++k) {
    ASSERT_EQ(hal.read_state(k, s), Code::kOk) << text(hal.fault());
    ASSERT_EQ(hal.write_torque(k, vec(100.0, 12.0)), Code::kOk) << text(hal.fault());
  }
  ASSERT_EQ(hal.read_state(30, s), Code::kOk);
  ASSERT_TRUE(held);
  EXPECT_EQ(s.sample_tick, 29);
  r.bus->pending().push_back(late);  // arrives after its window, before SYNC 31
  ASSERT_EQ(hal.read_state(31, s), Code::kOk) << text(hal.fault());
  EXPECT_EQ(s.sample_tick, 31);
  EXPECT_EQ(hal.counters().tpdo_late_dropped, 1u);
  EXPECT_EQ(hal.counters().stale_or_duplicate, 0u) << "the late TPDO passed for SYNC 31's";
  // Tick 31's position is node 2's TPDO of SYNC 31 (the last 0x182 on the log), not 30's.
  hal::CanFrame last{};
  for (const hal::CanFrame& f : r.bus->log) {
    if (f.id == 0x182) last = f;
  }
  std::int32_t pos = 0;
  std::memcpy(&pos, last.data.data(), 4);
  std::int32_t pos_late = 0;
  std::memcpy(&pos_late, late.data.data(), 4);
  ASSERT_NE(pos, pos_late);
  const double lsb = r.cfg.drive[1].scale.position_lsb_rad();
  EXPECT_NEAR(s.q_rad(1), pos * lsb + r.cfg.drive[1].scale.position_offset_rad, 1e-12);
  ASSERT_EQ(hal.write_torque(31, vec(100.0, 12.0)), Code::kOk);
}

// The TPDO of the SYNC an iteration's last RPDOs were owed, later than prepare_iteration's
// bounded wait for it: dropped at SYNC 0, never taken for SYNC 0's.
TEST(Cia402Cycle, TpdoOfTheLastSyncAfterPrepareIsNotSyncZeros) {
  Rig r;
  r.cfg.lockstep_tpdo_wait = false;  // the real-time cycle (paper_cia402_config is lockstep)
  Cia402Hal hal(*r.bus, r.cfg);
  enable(hal);
  if (HasFatalFailure()) return;
  hal::JointState s{};
  for (Tick k = 0; k < 10; ++k) {
    ASSERT_EQ(hal.read_state(k, s), Code::kOk) << text(hal.fault());
    ASSERT_EQ(hal.write_torque(k, vec(100.0, 12.0)), Code::kOk) << text(hal.fault());
  }
  bool held = false;
  hal::CanFrame late{};
  r.bus->drop_from_drives = [&](const hal::CanFrame& f) {
    if (f.id != 0x182 || held) return false;
    late = f;  // node 2's TPDO of SYNC 10, sent by prepare_iteration
    held = true;
    return true;
  };
  ASSERT_EQ(hal.prepare_iteration(vec(0.0, 1.0), vec(0.0, 0.0)), Code::kOk) << text(hal.fault());
  ASSERT_TRUE(held);
  r.bus->drop_from_drives = nullptr;
  r.bus->pending().push_back(late);
  ASSERT_EQ(hal.read_state(0, s), Code::kOk) << text(hal.fault());
  EXPECT_EQ(s.sample_tick, 0);
  EXPECT_EQ(hal.counters().tpdo_late_dropped, 1u);
  EXPECT_EQ(hal.counters().stale_or_duplicate, 0u) << "the late TPDO passed for SYNC 0's";
  EXPECT_NEAR(s.q_rad(1), 1.0, 1e-5);  // the reset's q0, not where iteration 0 left the arm
}

// The RPDO margin: (t_sync_k + period) - (after the last RPDO of tick k), min and negatives.
TEST(Cia402Cycle, RpdoMarginIsMeasured) {
  Rig r;
  r.cfg.lockstep_tpdo_wait = false;  // the real-time cycle (paper_cia402_config is lockstep)
  Cia402Hal hal(*r.bus, r.cfg);
  enable(hal);
  if (HasFatalFailure()) return;
  EXPECT_EQ(hal.counters().rpdo_margins, 0u);
  hal::JointState s{};
  for (Tick k = 0; k < 10; ++k) {
    ASSERT_EQ(hal.read_state(k, s), Code::kOk);
    r.bus->advance(300'000);  // the controller's 0.3 ms
    ASSERT_EQ(hal.write_torque(k, vec(100.0, 12.0)), Code::kOk);
  }
  EXPECT_EQ(hal.counters().rpdo_margins, 10u);
  EXPECT_EQ(hal.counters().rpdo_margin_negative, 0u);
  EXPECT_GT(hal.counters().rpdo_margin_min_ns, 600'000);
  EXPECT_LT(hal.counters().rpdo_margin_min_ns, 700'000);
  ASSERT_EQ(hal.read_state(10, s), Code::kOk);
  r.bus->advance(1'200'000);  // a tick that overran its period
  ASSERT_EQ(hal.write_torque(10, vec(100.0, 12.0)), Code::kOk);
  EXPECT_EQ(hal.counters().rpdo_margins, 11u);
  EXPECT_EQ(hal.counters().rpdo_margin_negative, 1u);
  EXPECT_LT(hal.counters().rpdo_margin_min_ns, -200'000);
  EXPECT_GT(hal.counters().rpdo_margin_min_ns, -300'000);
  std::printf("RPDO margin: min %.3f ms, %llu negative of %llu\n",
              1e-6 * static_cast<double>(hal.counters().rpdo_margin_min_ns),
              static_cast<unsigned long long>(hal.counters().rpdo_margin_negative),
              static_cast<unsigned long long>(hal.counters().rpdo_margins));
}

// lockstep_tpdo_wait (a virtual plant on a slow host): no window, the old wait of
// tpdo_timeout_s and a miss is the fault at once, with the same frame order.
TEST(Cia402Cycle, LockstepWaitsTheTimeoutAndFaultsAtOnce) {
  sim::FaultPlan f{};
  f.kind = sim::InjectedFault::kSilentTpdo;
  f.node = 2;
  f.at_step = 20;
  Rig r(f);
  r.cfg.lockstep_tpdo_wait = false;  // the real-time cycle (paper_cia402_config is lockstep)
  r.cfg.lockstep_tpdo_wait = true;
  Cia402Hal hal(*r.bus, r.cfg);
  enable(hal);
  if (HasFatalFailure()) return;
  hal::JointState s{};
  for (Tick k = 0; k < 20; ++k) {
    ASSERT_EQ(hal.read_state(k, s), Code::kOk) << text(hal.fault());
    ASSERT_EQ(hal.write_torque(k, vec(100.0, 12.0)), Code::kOk) << text(hal.fault());
  }
  const std::int64_t t0 = r.bus->now_ns();
  EXPECT_EQ(hal.read_state(20, s), Code::kHalTimeout);
  EXPECT_GE(r.bus->now_ns() - t0, 250'000'000);
  EXPECT_EQ(text(hal.fault()), "drive 2 (node 2, joint 2): TPDO of this SYNC missing at tick 20");
  EXPECT_EQ(hal.counters().stale_cycles, 0u);
}

}  // namespace
}  // namespace aslpd::cia402
