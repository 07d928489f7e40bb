// The virtual drives in wall-clock mode (issue 20), in memory with a clock of the test's own:
// SYNCs stop -> the RPDO event timer fires -> the fault reaction ramps the torque at 0x6087
// -> power off -> the arm falls under gravity until the brake grips brake_engage_s later,
// the fall checked against a hand estimate from the arm's dynamics at the stop pose (not the
// drives' integrator); an immediate brake and no ramp -> no fall; regular SYNCs at the
// period -> the same arm as SYNC-locked mode to the integration error; SYNC-locked mode still
// freezes the arm (today's behaviour); the catch-up bound counts its overruns.
// Raw CAN frames written out by hand from CiA 301 / CiA 402 (no master code).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <vector>

#include "aslpd/sim/virtual_drives.hpp"
#include "vd_bench.hpp"

namespace aslpd::sim {
namespace {

using testing::byte;
using testing::download;
using testing::raw;
using testing::upload;

constexpr std::int64_t kMs = 1'000'000;
// 20 N m rated: 0x6071 steps of 0.02 N m, fine enough that the holding torques below leave
// < 0.003 N m of gravity unbalanced (the arm stays put before the stop).
constexpr std::uint32_t kRated_mNm = 20000;
constexpr double kLsb_Nm = 0.02;

// The paper's arm (sim/include/aslpd/sim/serial_arm.hpp defaults), written out again here.
constexpr double kM1 = 10.0, kM2 = 5.0, kL1 = 1.0, kLc1 = 0.5, kLc2 = 0.25, kI1 = 0.83,
                 kI2 = 0.3, kG = 9.81;

// Gravity torques at q = (0, 0) (both links horizontal: the largest), by hand.
constexpr double kG1_Nm = (kM1 * kLc1 + kM2 * kL1) * kG + kM2 * kLc2 * kG;  // 110.3625
constexpr double kG2_Nm = kM2 * kLc2 * kG;                                  // 12.2625

// The arm's acceleration from rest at q = (0, 0) with no torque: D^-1 (-G), D by hand
// (Spong / Craig form at q2 = 0, cos q2 = 1).
void free_fall_acceleration(double& a1, double& a2) {
  const double d11 = kM1 * kLc1 * kLc1 + kI1 + kM2 * (kL1 * kL1 + kLc2 * kLc2 + 2 * kL1 * kLc2) + kI2;
  const double d12 = kM2 * (kLc2 * kLc2 + kL1 * kLc2) + kI2;
  const double d22 = kM2 * kLc2 * kLc2 + kI2;
  const double det = d11 * d22 - d12 * d12;
  a1 = -(d22 * kG1_Nm - d12 * kG2_Nm) / det;
  a2 = -(-d12 * kG1_Nm + d11 * kG2_Nm) / det;
}

std::uint32_t real32(float x) {
  std::uint32_t v = 0;
  std::memcpy(&v, &x, 4);
  return v;
}

CanFrame rpdo1(int node, int cw, int torque_pm) {
  const auto t = static_cast<std::uint32_t>(static_cast<std::uint16_t>(torque_pm));
  return raw(static_cast<std::uint32_t>(0x200 + node), {cw & 0xFF, cw >> 8, byte(t, 0), byte(t, 1)});
}

// Two drives on the arm, booted at t = 1 s, of the given clock; `got` holds the last reply.
struct Bench {
  VirtualDrivesConfig cfg{};
  std::unique_ptr<VirtualDrives> vd;
  std::int64_t now = 1'000'000'000;
  CanFrame out[VirtualDrives::kMaxOut];
  std::vector<CanFrame> got;
  Bench(PlantClock clock, double brake_engage_s, double disturbance = 0.0) {
    cfg.clock = clock;
    cfg.disturbance = disturbance;
    for (int d = 0; d < 2; ++d) {
      cfg.drive[d].node_id = static_cast<std::uint8_t>(d + 1);
      cfg.drive[d].rated_torque_mNm = kRated_mNm;
      cfg.drive[d].brake_engage_s = brake_engage_s;
    }
    vd = std::make_unique<VirtualDrives>(cfg);
    got.assign(out, out + vd->boot(now, out));
  }
  void send(const CanFrame& f) { got.assign(out, out + vd->handle(f, now, out)); }
  void poll() { got.assign(out, out + vd->poll(now, out)); }
  std::uint32_t read(int node, int index, int sub) {
    send(upload(node, index, sub));
    for (const CanFrame& f : got) {
      if (f.id == 0x580u + static_cast<std::uint32_t>(node) && f.data[0] != 0x80) {
        return static_cast<std::uint32_t>(f.data[4] | (f.data[5] << 8) | (f.data[6] << 16) |
                                          (f.data[7] << 24));
      }
    }
    ADD_FAILURE() << "no reply to upload 0x" << std::hex << index;
    return 0;
  }
  void ok(const CanFrame& req) {
    send(req);
    bool acked = false;
    for (const CanFrame& f : got) acked = acked || (f.id == req.id - 0x80u && f.data[0] == 0x60);
    EXPECT_TRUE(acked) << "download 0x" << std::hex << (req.data[1] | (req.data[2] << 8));
  }
  // RPDO1 = controlword + target torque, synchronous, event timer `timer_ms`; reaction
  // objects; the arm reset to (q1, q2) at rest; the holding torque preloaded; enabled (CST,
  // 1 ms), operational. All at one instant (no wall time passes while configuring).
  void setup(float q1, float q2, const int hold_pm[2], const std::uint32_t slope_pm_s[2],
             int fault_reaction, int timer_ms) {
    for (int node = 1; node <= 2; ++node) {
      const auto cob = static_cast<std::uint32_t>(0x200 + node);
      ok(download(node, 0x1400, 1, 4, 0x80000000u | cob));
      ok(download(node, 0x1400, 2, 1, 1));
      ok(download(node, 0x1400, 5, 2, static_cast<std::uint32_t>(timer_ms)));
      ok(download(node, 0x1600, 0, 1, 0));
      ok(download(node, 0x1600, 1, 4, 0x60400010u));
      ok(download(node, 0x1600, 2, 4, 0x60710010u));
      ok(download(node, 0x1600, 0, 1, 2));
      ok(download(node, 0x1400, 1, 4, cob));
      ok(download(node, 0x1006, 0, 4, 1000));
      ok(download(node, 0x6072, 0, 2, 10000));
      ok(download(node, 0x6087, 0, 4, slope_pm_s[node - 1]));
      ok(download(node, 0x605E, 0, 2, static_cast<std::uint32_t>(fault_reaction)));
      ok(download(node, 0x2F00, 1, 4, real32(node == 1 ? q1 : q2)));
      ok(download(node, 0x2F00, 2, 4, real32(0.0f)));
    }
    ok(download(1, 0x2F00, 3, 1, 1));  // reset the arm
    for (int node = 1; node <= 2; ++node) {
      ok(download(node, 0x6071, 0, 2, static_cast<std::uint16_t>(hold_pm[node - 1])));
      ok(download(node, 0x6060, 0, 1, 10));
      for (int cw : {0x06, 0x07, 0x0F}) ok(download(node, 0x6040, 0, 2, static_cast<std::uint32_t>(cw)));
      send(raw(0x000, {0x01, node}));
      ASSERT_EQ(vd->state(node - 1), DriveState::kOperationEnabled);
    }
  }
  // One cycle of a live master at 1 kHz: SYNC, then both torques 0.3 ms later.
  void cycle(int t1_pm, int t2_pm) {
    send(raw(0x080, {}));
    now += 300'000;
    send(rpdo1(1, 0x0F, t1_pm));
    send(rpdo1(2, 0x0F, t2_pm));
    now += 700'000;
  }
};

// Holding torques (per mille of 20 N m) for q = (0, 0), and slopes that bring both to zero
// in the same 27.59 ms (so one hand estimate covers the coupled arm).
constexpr int kHold[2] = {5518, 613};  // 110.36 and 12.26 N m
constexpr std::uint32_t kSlope[2] = {200000, 22218};
constexpr double kRamp_s = 5518.0 / 200000.0;

// What it could catch: drives that freeze a dead master's arm (today's SYNC-locked render),
// a reaction that skips its ramp or ramps at the wrong slope, a brake that grips at once or
// never, a fall counter that does not see the fall.
TEST(VirtualDrivesWallClock, SyncsStopTheReactionRampsThenTheArmFallsUntilTheBrakeGrips) {
  constexpr double kEngage_s = 0.05;
  Bench b(PlantClock::kWall, kEngage_s);
  b.setup(0.0f, 0.0f, kHold, kSlope, 2, 100);
  for (int k = 0; k < 50; ++k) b.cycle(kHold[0], kHold[1]);
  double q[2], v[2];
  b.vd->plant_state(q, v);
  EXPECT_LT(std::fabs(q[0]) + std::fabs(q[1]), 1e-5) << "the holding torque does not hold";
  const std::int64_t last_rpdo = b.now - 700'000;
  // The master dies: no SYNC, no RPDO. The drives are polled every 1 ms.
  std::int64_t stop_ns = 0;
  for (int t = 0; t < 300 && stop_ns == 0; ++t) {
    b.now += kMs;
    b.poll();
    if (b.vd->state(0) == DriveState::kFault) stop_ns = b.now;
  }
  ASSERT_NE(stop_ns, 0) << "the RPDO event timer never fired";
  EXPECT_GT(stop_ns - last_rpdo, 100 * kMs);
  EXPECT_LE(stop_ns - last_rpdo, 101 * kMs);
  EXPECT_EQ(b.vd->counters().rpdo_timeouts, 2u);
  EXPECT_EQ(b.vd->last_emcy(0), 0x8250);
  EXPECT_EQ(b.vd->counters().torque_ramps, 2u);
  // 10 ms into the ramp: fault reaction active, torque down by 0x6087 x 10 ms, brake off.
  for (int t = 0; t < 10; ++t) {
    b.now += kMs;
    b.poll();
  }
  EXPECT_EQ(b.read(1, 0x6041, 0), 0x021Fu);
  EXPECT_NEAR(b.vd->applied_torque_pm(0), 5518.0 - 200000.0 * 0.010, 2 * 20.0);
  EXPECT_FALSE(b.vd->brake_applied(0));
  // Until the brake has gripped and some more.
  for (int t = 0; t < 150; ++t) {
    b.now += kMs;
    b.poll();
  }
  EXPECT_EQ(b.read(1, 0x6041, 0), 0x0208u);  // fault
  for (int i = 0; i < 2; ++i) {
    EXPECT_TRUE(b.vd->brake_gripped(i)) << i;
    EXPECT_EQ(b.vd->applied_torque_pm(i), 0.0) << i;
    // The brake was commanded at the ramp's end, not at the stop.
    EXPECT_NEAR(static_cast<double>(b.vd->brake_applied_ns(i) - stop_ns) * 1e-9, kRamp_s, 2e-4) << i;
  }
  // Hand estimate: torque falls linearly to zero over T_r, so the net torque is -G t / T_r
  // and the arm (from rest) moves a0 T_r^2 / 6 with velocity a0 T_r / 2 at the ramp's end;
  // then free fall a0 for T_e: a0 (T_r^2 / 6 + T_r T_e / 2 + T_e^2 / 2). a0 = D^-1 (-G) at
  // the stop pose, held constant (the pose moves ~0.03 rad: a few 1e-4 of D and G).
  double a0[2];
  free_fall_acceleration(a0[0], a0[1]);
  const double tr = kRamp_s, te = kEngage_s;
  const auto& c = b.vd->counters();
  for (int i = 0; i < 2; ++i) {
    const double expected = std::fabs(a0[i]) * (tr * tr / 6 + tr * te / 2 + te * te / 2);
    std::printf("joint %d: fall %.5f rad (hand estimate %.5f), standstill after %.4f s\n", i + 1,
                c.stop_fall_max_rad[i], expected, c.stop_standstill_max_s[i]);
    EXPECT_GT(c.stop_fall_max_rad[i], 0.01) << i;
    EXPECT_NEAR(c.stop_fall_max_rad[i], expected, 0.01 * expected) << i;
    EXPECT_EQ(c.stops[i], 1u);
    EXPECT_FALSE(c.stop_moving[i]);
    EXPECT_NEAR(c.stop_standstill_max_s[i], tr + te, 3e-4) << i;
  }
  // Held: nothing moves any more.
  b.vd->plant_state(q, v);
  EXPECT_EQ(v[0], 0.0);
  EXPECT_EQ(v[1], 0.0);
  EXPECT_EQ(c.wall_overruns, 0u);
}

// What it could catch: an immediate reaction (0x605E = 0) that still ramps, a brake with no
// engage time that does not grip at once (either owner), a fall counted where none happened.
TEST(VirtualDrivesWallClock, ImmediateBrakeAndNoRampNoFall) {
  for (bool master_brake : {false, true}) {
    Bench b(PlantClock::kWall, 0.0);
    b.setup(0.0f, 0.0f, kHold, kSlope, 0, 100);
    if (master_brake) {
      for (int node = 1; node <= 2; ++node) {
        b.ok(download(node, 0x60FE, 2, 4, 1));  // the master owns the brake ...
        b.ok(download(node, 0x60FE, 1, 4, 0));  // ... and has released it
      }
    }
    for (int k = 0; k < 20; ++k) b.cycle(kHold[0], kHold[1]);
    for (int t = 0; t < 200; ++t) {
      b.now += kMs;
      b.poll();
    }
    const auto& c = b.vd->counters();
    for (int i = 0; i < 2; ++i) {
      EXPECT_EQ(b.vd->state(i), DriveState::kFault);
      EXPECT_TRUE(b.vd->brake_gripped(i)) << master_brake;
      EXPECT_EQ(c.stops[i], 1u);
      EXPECT_LT(c.stop_fall_max_rad[i], 1e-6) << i << " master brake " << master_brake;
      EXPECT_LE(c.stop_standstill_max_s[i], 1e-4) << i;
      EXPECT_FALSE(c.stop_moving[i]);
    }
    EXPECT_EQ(c.torque_ramps, 0u);
  }
}

// What it could catch: wall mode latching the torque at the wrong SYNC (a period early or
// late: ~1e-3 rad here), sampling at the wrong instant, a plant clock (disturbance d(t)) that
// drifts from the SYNC-locked one. The two modes differ only in the integration: ten RK4
// steps of 100 us against one of 1 ms per period.
TEST(VirtualDrivesWallClock, RegularSyncsMatchSyncLockedMode) {
  Bench s(PlantClock::kSync, 0.05, 1.0), w(PlantClock::kWall, 0.05, 1.0);
  const int hold[2] = {0, 0};
  for (Bench* b : {&s, &w}) b->setup(0.3f, -0.4f, hold, kSlope, 2, 100);
  double max_dq = 0.0, max_q = 0.0;
  for (int k = 0; k < 400; ++k) {
    // A torque that moves the arm (per mille of 20 N m): gravity-ish plus a swing.
    const int t1 = static_cast<int>(4000 + 3000 * std::sin(0.02 * k));
    const int t2 = static_cast<int>(500 + 800 * std::cos(0.03 * k));
    // Both at SYNC k (SYNC-locked: stepped there; wall: integrated up to it), then the
    // master's torques 0.3 ms later.
    for (Bench* b : {&s, &w}) b->send(raw(0x080, {}));
    double qs[2], vs[2], qw[2], vw[2];
    s.vd->plant_state(qs, vs);
    w.vd->plant_state(qw, vw);
    for (int j = 0; j < 2; ++j) {
      max_dq = std::fmax(max_dq, std::fabs(qs[j] - qw[j]));
      max_q = std::fmax(max_q, std::fabs(qs[j] - (j == 0 ? 0.3 : -0.4)));
    }
    for (Bench* b : {&s, &w}) {
      b->now += 300'000;
      b->send(rpdo1(1, 0x0F, t1));
      b->send(rpdo1(2, 0x0F, t2));
      b->now += 700'000;
    }
  }
  std::printf("wall vs SYNC-locked over 0.4 s: max |dq| %.3g rad (the arm moved %.3f rad)\n",
              max_dq, max_q);
  EXPECT_GT(max_q, 0.1);  // it did move
  EXPECT_LT(max_dq, 1e-6);
  EXPECT_EQ(w.vd->counters().steps, s.vd->counters().steps);
}

// Today's behaviour, kept: SYNC-locked drives freeze the arm on a stop (no fall, no wall
// counters). What it could catch: wall-mode code leaking into the default mode.
TEST(VirtualDrivesWallClock, SyncLockedModeStillFreezesTheArm) {
  Bench b(PlantClock::kSync, 0.05);
  b.setup(0.0f, 0.0f, kHold, kSlope, 2, 100);
  for (int k = 0; k < 50; ++k) b.cycle(kHold[0], kHold[1]);
  double q0[2], v0[2], q[2], v[2];
  b.vd->plant_state(q0, v0);
  for (int t = 0; t < 300; ++t) {
    b.now += kMs;
    b.poll();
  }
  EXPECT_EQ(b.vd->state(0), DriveState::kFault);
  EXPECT_EQ(b.read(1, 0x6041, 0), 0x0208u);
  b.vd->plant_state(q, v);
  EXPECT_EQ(q[0], q0[0]);
  EXPECT_EQ(q[1], q0[1]);
  EXPECT_EQ(v[0], 0.0);
  const auto& c = b.vd->counters();
  EXPECT_EQ(c.wall_steps, 0u);
  EXPECT_EQ(c.torque_ramps, 0u);
  EXPECT_EQ(c.stops[0], 0u);
  EXPECT_EQ(c.stop_fall_max_rad[0], 0.0);
}

// What it could catch: a plant that silently falls behind the wall clock (drops time) when a
// call comes late, or one that never catches up.
TEST(VirtualDrivesWallClock, CatchUpIsBoundedCountedAndCarriedOver) {
  VirtualDrivesConfig cfg{};
  cfg.clock = PlantClock::kWall;
  cfg.wall_max_steps_per_call = 100;  // 10 ms of arm time per call
  cfg.drive[0].node_id = 1;
  cfg.drive[1].node_id = 2;
  VirtualDrives vd(cfg);
  CanFrame out[VirtualDrives::kMaxOut];
  std::int64_t now = 1'000'000'000;
  vd.boot(now, out);
  now += 35 * kMs;  // a call 35 ms late: 350 steps due
  vd.poll(now, out);
  EXPECT_EQ(vd.counters().wall_steps, 100u);
  EXPECT_EQ(vd.counters().wall_overruns, 1u);
  EXPECT_EQ(vd.counters().wall_lag_max_ns, 35 * kMs);
  for (int k = 0; k < 3; ++k) vd.poll(now, out);  // the backlog, 100 steps a call
  EXPECT_EQ(vd.counters().wall_steps, 350u);
  EXPECT_EQ(vd.counters().wall_overruns, 3u);
  vd.poll(now, out);
  EXPECT_EQ(vd.counters().wall_steps, 350u);
}

}  // namespace
}  // namespace aslpd::sim
