// The CiA 402 master (hal/cia402) against the virtual drives (sim/virtual_drives) in
// memory: bring-up, refusals, the closed loop number for number with the in-process
// backend, faults and watchdogs. The same pair over a real vcan0: tests/hil.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "aslpd/cia402/cia402_hal.hpp"
#include "rig.hpp"
#include "safety_policy.hpp"
#include "serial_study.hpp"

namespace aslpd::cia402 {
namespace {

using Rig = testing::Cia402Rig;
using testing::text;

// A fault of kind injected into node (the rest of the plan as the test sets it).
sim::FaultPlan fault(sim::InjectedFault kind, std::uint8_t node) {
  sim::FaultPlan f{};
  f.kind = kind;
  f.node = node;
  return f;
}

TEST(Cia402Master, BringUpToOperationEnabledInCstAndOrderlyShutdown) {
  Rig r;
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  ASSERT_EQ(hal.activate(), Code::kOk) << text(hal.fault());
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(r.vd->state(i), sim::DriveState::kOperationEnabled);
    EXPECT_EQ(r.vd->nmt_state(i), 0x05);
    EXPECT_EQ(hal.info(i).mode_display, 10);
    EXPECT_EQ(hal.info(i).device_type, 0x00020192u);
    EXPECT_EQ(hal.info(i).rated_torque_mNm, 200000u);
    EXPECT_EQ(hal.info(i).encoder_increments, 1048576u);
  }
  // The RPDO1 configuration of node 1, byte for byte and in the CiA 301 order (the writes:
  // the probe that reads 0x1400:01 first is not part of it).
  std::vector<hal::CanFrame> pdo;
  for (const auto& f : r.bus->log) {
    if (f.id == 0x601 && (f.data[2] == 0x14 || f.data[2] == 0x16) && f.data[1] == 0x00 &&
        f.data[0] != 0x40) {
      pdo.push_back(f);
    }
  }
  const std::uint8_t want[][8] = {
      {0x23, 0x00, 0x14, 0x01, 0x01, 0x02, 0x00, 0x80},  // invalidate COB-ID 0x201
      {0x2F, 0x00, 0x14, 0x02, 0x01, 0x00, 0x00, 0x00},  // transmission type 1 (every SYNC)
      {0x2B, 0x00, 0x14, 0x05, 0xF4, 0x01, 0x00, 0x00},  // event timer 500 ms
      {0x2F, 0x00, 0x16, 0x00, 0x00, 0x00, 0x00, 0x00},  // sub0 = 0
      {0x23, 0x00, 0x16, 0x01, 0x10, 0x00, 0x40, 0x60},  // 0x6040:00, 16 bits
      {0x23, 0x00, 0x16, 0x02, 0x10, 0x00, 0x71, 0x60},  // 0x6071:00, 16 bits
      {0x2F, 0x00, 0x16, 0x00, 0x02, 0x00, 0x00, 0x00},  // sub0 = 2
      {0x23, 0x00, 0x14, 0x01, 0x01, 0x02, 0x00, 0x00},  // validate
  };
  ASSERT_EQ(pdo.size(), 8u);
  for (std::size_t i = 0; i < 8; ++i) {
    EXPECT_EQ(std::memcmp(pdo[i].data.data(), want[i], 8), 0) << "SDO " << i;
  }
  ASSERT_EQ(hal.deactivate(), Code::kOk);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(r.vd->state(i), sim::DriveState::kSwitchOnDisabled);
    EXPECT_EQ(r.vd->nmt_state(i), 0x04);
  }
}

TEST(Cia402Master, SdoAbortDuringConfigurationNamesObjectAndDrive) {
  sim::FaultPlan f = fault(sim::InjectedFault::kSdoAbort, 2);
  f.sdo_index = 0x6072;
  Rig r(f);
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  EXPECT_EQ(hal.activate(), Code::kHalDeviceFault);
  EXPECT_EQ(hal.fault().error, Error::kSdoAbort);
  EXPECT_EQ(text(hal.fault()),
            "drive 2 (node 2, joint 2): SDO abort 0x08000020 (data cannot be transferred or stored "
            "to the application) writing 0x6072:00");
  EXPECT_NE(r.vd->state(0), sim::DriveState::kOperationEnabled);
}

TEST(Cia402Master, SdoTimeoutIsRetriedThenReportedAndAborted) {
  Rig r;
  r.cfg.drive[1].sdo_timeout_s = 0.25;
  r.cfg.drive[1].sdo_retries = 2;
  r.bus->drop_to_drives = [](const hal::CanFrame& fr) {
    return fr.id == 0x602 && fr.data[0] == 0x40 && fr.data[1] == 0x00 && fr.data[2] == 0x10;
  };
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  const std::int64_t t0 = r.bus->now_ns();
  EXPECT_EQ(hal.activate(), Code::kHalTimeout);
  const double took_s = static_cast<double>(r.bus->now_ns() - t0) * 1e-9;
  EXPECT_EQ(hal.fault().error, Error::kSdoTimeout);
  EXPECT_EQ(hal.counters().sdo_retries, 2u);
  EXPECT_GE(took_s, 0.75);
  EXPECT_LT(took_s, 0.9);
  EXPECT_EQ(text(hal.fault()), "drive 2 (node 2, joint 2): SDO timeout reading 0x1000:00");
  // The master told the server it gave up: abort 0x05040000 on 0x1000:00.
  bool aborted = false;
  const std::uint8_t abort_frame[8] = {0x80, 0x00, 0x10, 0x00, 0x00, 0x00, 0x04, 0x05};
  for (const auto& fr : r.bus->log) {
    aborted = aborted || (fr.id == 0x602 && fr.len == 8 && std::memcmp(fr.data.data(), abort_frame, 8) == 0);
  }
  EXPECT_TRUE(aborted);
}

TEST(Cia402Master, MissingBootUpNamesTheDrive) {
  Rig r;
  r.bus->drop_from_drives = [](const hal::CanFrame& fr) { return fr.id == 0x702; };
  r.cfg.drive[1].boot_timeout_s = 0.5;
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  EXPECT_EQ(hal.activate(), Code::kHalTimeout);
  EXPECT_EQ(text(hal.fault()), "drive 2 (node 2, joint 2): no boot-up message");
}

TEST(Cia402Master, BusLoadRefusedAtConfigure) {
  Rig r;
  {
    Cia402Hal hal(*r.bus, r.cfg);
    EXPECT_EQ(hal.configure(1e-3), Code::kOk);  // 515 bits/ms + heartbeats: 51.7 %
    EXPECT_NEAR(hal.bus_load().load, 0.515 + 0.00195, 1e-9);
    EXPECT_EQ(hal.configure(0.5e-3), Code::kConfigLimitInvalid);  // 2 kHz: 103 %
    EXPECT_EQ(hal.fault().error, Error::kConfigBusLoad);
  }
  r.cfg.statusword_cyclic = true;
  Cia402Hal hal(*r.bus, r.cfg);
  EXPECT_EQ(hal.configure(1e-3), Code::kConfigLimitInvalid);  // 665 bits/ms: 66.7 % > 60 %
  EXPECT_EQ(hal.bus_load().bits_per_cycle, 665);
  r.cfg.max_bus_load = 0.7;
  Cia402Hal relaxed(*r.bus, r.cfg);
  EXPECT_EQ(relaxed.configure(1e-3), Code::kOk);
}

TEST(Cia402Master, ConfigurationRefusals) {
  Rig r;
  Cia402Config c = r.cfg;
  c.drive[1].node_id = 1;
  EXPECT_EQ(Cia402Hal(*r.bus, c).configure(1e-3), Code::kConfigLimitInvalid);
  c = r.cfg;
  c.drive[0].scale.sign = 0;
  EXPECT_EQ(Cia402Hal(*r.bus, c).configure(1e-3), Code::kConfigLimitInvalid);
  c = r.cfg;
  c.drive[0].max_torque_Nm = 7000.0;  // 35 000 per mille does not fit 0x6071 (INT16)
  EXPECT_EQ(Cia402Hal(*r.bus, c).configure(1e-3), Code::kConfigLimitInvalid);
  EXPECT_EQ(Cia402Hal(*r.bus, r.cfg).configure(1.0 / 3000.0), Code::kConfigRate);  // 333.33 us
}

// Study over the virtual drives in memory vs in-process with the same delay and resolutions.
std::vector<IterationReport> run(tools::SerialStudy& s, int iterations) {
  std::vector<IterationReport> out;
  for (int j = 0; j < iterations; ++j) out.push_back(s.run_iteration(j));
  return out;
}

tools::SerialStudyConfig base(double rate_hz, int iterations) {
  tools::SerialStudyConfig c{};
  c.rate_hz = rate_hz;
  c.iterations = iterations;
  c.trace_iterations.clear();
  return c;
}

// The same study over the rig's drives (its master configuration as it is now).
tools::SerialStudyConfig over_rig(const Rig& r, double rate_hz, int iterations) {
  tools::SerialStudyConfig c = base(rate_hz, iterations);
  c.backend = tools::Backend::kCia402;
  c.cia402 = r.cfg;
  c.cia402_bus = r.bus.get();
  return c;
}

tools::SerialStudyConfig inprocess_equivalent(tools::SerialStudyConfig c) {
  c.backend = tools::Backend::kInProcess;
  c.actuation_delay_ticks = 1;
  c.sensor = tools::cia402_equivalent_sensor(tools::paper_cia402_config());
  return c;
}

TEST(Cia402Master, NineIterationsEqualTheInProcessRunWithTheSameDelayAndResolution) {
  Rig r;
  tools::SerialStudyConfig c = over_rig(r, 1000.0, 9);
  tools::SerialStudy over;
  ASSERT_EQ(over.configure(c), "");
  const auto a = run(over, 9);
  tools::SerialStudy inproc;
  ASSERT_EQ(inproc.configure(inprocess_equivalent(base(1000.0, 9))), "");
  const auto b = run(inproc, 9);
  for (int j = 0; j < 9; ++j) {
    ASSERT_EQ(a[static_cast<std::size_t>(j)].result, Code::kOk) << j << ": " << text(over.cia402_hal()->fault());
    for (int i = 0; i < 2; ++i) {
      // Same physics, same quantisation formulas: equal to the last bit.
      EXPECT_EQ(a[static_cast<std::size_t>(j)].metrics.max_abs_e_rad[i], b[static_cast<std::size_t>(j)].metrics.max_abs_e_rad[i]) << j;
      EXPECT_EQ(a[static_cast<std::size_t>(j)].metrics.max_abs_edot_rad_s[i], b[static_cast<std::size_t>(j)].metrics.max_abs_edot_rad_s[i]) << j;
    }
  }
  EXPECT_EQ(r.vd->counters().steps, 9u * 5000u);
  EXPECT_EQ(over.cia402_hal()->counters().stale_or_duplicate, 0u);
  EXPECT_EQ(r.vd->counters().rpdo_length_errors, 0u);
}

TEST(Cia402Master, ReadForAnotherTickReadsAsStale) {
  Rig r;
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  ASSERT_EQ(hal.activate(), Code::kOk);
  JointVector q0(2), v0(2);
  q0 << 0.0, 1.0;
  v0 << 3.0, 0.0;
  ASSERT_EQ(hal.prepare_iteration(q0, v0), Code::kOk);
  hal::JointState s{};
  ASSERT_EQ(hal.read_state(0, s), Code::kOk);
  EXPECT_EQ(s.sample_tick, 0);
  EXPECT_NEAR(s.q_rad(1), 1.0, 1e-5);
  EXPECT_NEAR(s.qdot_rad_s(0), 3.0, 1e-5);
  ASSERT_EQ(hal.read_state(5, s), Code::kOk);
  EXPECT_EQ(s.sample_tick, 0);  // not the tick asked for: the controller refuses it
  JointVector t(2);
  t << 2000.0, 0.0;  // beyond max_torque_Nm: refused, nothing sent
  const std::size_t before = r.bus->log.size();
  EXPECT_EQ(hal.write_torque(0, t), Code::kHalWriteFailed);
  EXPECT_EQ(hal.fault().error, Error::kTorqueLimit);
  EXPECT_EQ(r.bus->log.size(), before);
}

TEST(Cia402Master, VelocityFromPositionDifferences) {
  Rig r;
  r.cfg.drive[0].velocity_from_position = true;
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  ASSERT_EQ(hal.activate(), Code::kOk);
  JointVector q0(2), v0(2), t(2);
  q0 << 0.0, 1.0;
  v0 << 3.0, 0.0;
  t << 0.0, 0.0;
  ASSERT_EQ(hal.prepare_iteration(q0, v0), Code::kOk);
  hal::JointState s0{}, s1{}, again{};
  ASSERT_EQ(hal.read_state(0, s0), Code::kOk);
  EXPECT_NEAR(s0.qdot_rad_s(0), 3.0, 1e-5);  // first sample: the drive's own velocity
  ASSERT_EQ(hal.write_torque(0, t), Code::kOk);
  ASSERT_EQ(hal.read_state(1, s1), Code::kOk);
  ASSERT_EQ(hal.read_state(1, again), Code::kOk);
  const double lsb = r.cfg.drive[0].scale.position_lsb_rad();
  const double dq = std::round(s1.q_rad(0) / lsb) - std::round(s0.q_rad(0) / lsb);
  EXPECT_DOUBLE_EQ(s1.qdot_rad_s(0), dq * lsb / 1e-3);
  EXPECT_EQ(again.qdot_rad_s(0), s1.qdot_rad_s(0));  // reading twice changes nothing
  EXPECT_NE(s1.qdot_rad_s(1), 0.0);                   // joint 2 keeps the drive's 0x606C
}

TEST(Cia402Master, DriveFaultMidRunStopsEveryDriveWithinTwoCyclesAndKeepsTheFeedforward) {
  sim::FaultPlan f = fault(sim::InjectedFault::kFault, 1);
  f.at_step = 5000 + 2500;  // iteration 1, t = 2.5 s
  Rig r(f);
  tools::SerialStudyConfig c = over_rig(r, 1000.0, 3);
  tools::SerialStudy over;
  ASSERT_EQ(over.configure(c), "");
  ASSERT_EQ(over.run_iteration(0).result, Code::kOk);
  const IterationReport bad = over.run_iteration(1);
  EXPECT_EQ(bad.result, Code::kHalDeviceFault);
  const Cia402Hal& hal = *over.cia402_hal();
  EXPECT_EQ(hal.fault().error, Error::kEmcy);
  EXPECT_EQ(hal.fault().emcy_code, 0x2310);
  EXPECT_EQ(text(hal.fault()).rfind("drive 1 (node 1, joint 1): EMCY 0x2310 (continuous over-current", 0), 0u)
      << text(hal.fault());
  EXPECT_EQ(r.vd->state(0), sim::DriveState::kFault);
  EXPECT_EQ(r.vd->state(1), sim::DriveState::kSwitchOnDisabled);  // quick stop, 0x605A = 2
  EXPECT_EQ(hal.safe_confirmed(), 2);
  // What `aslpd run` reports from it (issue 14): each drive by its state after the stop.
  const cli::safety::SafeStopOutcome outcome = cli::safety::safe_stop_outcome(hal);
  EXPECT_EQ(cli::safety::describe(outcome), "safe stop confirmed by drive 1 (node 1), drive 2 (node 2)");
  EXPECT_EQ(cli::safety::exit_code_after_stop(3, outcome), 3);
  // On the bus: EMCY of node 1, then node 2's quick stop (RPDO controlword 0x0002) before
  // the second SYNC after it.
  std::size_t emcy = 0, stop = 0;
  for (std::size_t i = 0; i < r.bus->log.size(); ++i) {
    const auto& fr = r.bus->log[i];
    if (emcy == 0 && fr.id == 0x081 && fr.len == 8 && fr.data[0] == 0x10 && fr.data[1] == 0x23) emcy = i;
    if (emcy != 0 && stop == 0 && fr.id == 0x202 && fr.len == 4 && fr.data[0] == 0x02 && fr.data[1] == 0x00) stop = i;
  }
  ASSERT_GT(emcy, 0u);
  ASSERT_GT(stop, emcy);
  int syncs = 0;
  for (std::size_t i = emcy; i < stop; ++i) syncs += r.bus->log[i].id == 0x080 ? 1 : 0;
  EXPECT_LE(syncs, 1) << "quick stop sent after " << syncs << " SYNCs";
  ASSERT_LT(stop + 1, r.bus->log.size());
  EXPECT_EQ(r.bus->log[stop + 1].id, 0x080u);  // and a SYNC right away, so it acts now
  // The feedforward of iteration 0 is what iteration 1 would have read: unchanged.
  tools::SerialStudy ref;
  ASSERT_EQ(ref.configure(inprocess_equivalent(base(1000.0, 3))), "");
  ASSERT_EQ(ref.run_iteration(0).result, Code::kOk);
  JointVector ff_a(2), ff_b(2);
  for (Tick k : {0, 1, 1000, 2500, 4999}) {
    over.controller().store().read(k, ff_a);
    ref.controller().store().read(k, ff_b);
    EXPECT_EQ(ff_a(0), ff_b(0)) << k;
    EXPECT_EQ(ff_a(1), ff_b(1)) << k;
  }
  // Nothing more is accepted until the next iteration is prepared.
  EXPECT_TRUE(hal.safe_stopped());
}

TEST(Cia402Master, SilentTpdoIsATimeoutNamingTheDrive) {
  sim::FaultPlan f = fault(sim::InjectedFault::kSilentTpdo, 2);
  f.at_step = 100;
  Rig r(f);
  tools::SerialStudyConfig c = over_rig(r, 1000.0, 1);
  tools::SerialStudy over;
  ASSERT_EQ(over.configure(c), "");
  EXPECT_EQ(over.run_iteration(0).result, Code::kHalTimeout);
  EXPECT_EQ(text(over.cia402_hal()->fault()), "drive 2 (node 2, joint 2): TPDO of this SYNC missing at tick 100");
  EXPECT_EQ(r.vd->state(0), sim::DriveState::kSwitchOnDisabled);
}

TEST(Cia402Master, LostDriveHeartbeatIsAFault) {
  sim::FaultPlan f = fault(sim::InjectedFault::kSilentHeartbeat, 2);
  f.at_step = 100;
  Rig r(f);
  r.cfg.drive_heartbeat_period_s = 0.005;
  r.cfg.drive[0].heartbeat_timeout_s = 0.02;
  r.cfg.drive[1].heartbeat_timeout_s = 0.02;
  tools::SerialStudyConfig c = over_rig(r, 1000.0, 1);
  tools::SerialStudy over;
  ASSERT_EQ(over.configure(c), "");
  EXPECT_EQ(over.run_iteration(0).result, Code::kHalTimeout);
  EXPECT_EQ(over.cia402_hal()->fault().error, Error::kHeartbeatLost);
  EXPECT_EQ(over.cia402_hal()->fault().node, 2);
}

// Both drives enabled and ten cycles of torque t = (10, 5) N m commanded.
void run_ten_cycles(Cia402Hal& hal, const JointVector& t) {
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  ASSERT_EQ(hal.activate(), Code::kOk);
  JointVector q0(2), v0(2);
  q0 << 0.0, 1.0;
  v0 << 3.0, 0.0;
  ASSERT_EQ(hal.prepare_iteration(q0, v0), Code::kOk);
  hal::JointState s{};
  for (Tick k = 0; k < 10; ++k) {
    ASSERT_EQ(hal.read_state(k, s), Code::kOk);
    ASSERT_EQ(hal.write_torque(k, t), Code::kOk);
  }
}

// A drive that reboots while no iteration runs (between two, during the reset or the
// return move's preparation) has lost its configuration: the next iteration must not start
// on it. The boot-up arrives where no fault is recorded (the master is between iterations),
// and prepare_iteration clears the last iteration's fault: it must still refuse.
TEST(Cia402Master, BootUpBetweenIterationsRefusesTheNextIteration) {
  Rig r;
  Cia402Hal hal(*r.bus, r.cfg);
  JointVector q0(2), v0(2), t(2);
  q0 << 0.0, 1.0;
  v0 << 3.0, 0.0;
  t << 0.0, 0.0;
  run_ten_cycles(hal, t);
  // Iteration over; node 2 (or a second node 2) sends its boot-up before the next one.
  hal::CanFrame boot{};
  boot.id = 0x702;
  boot.len = 1;
  boot.data[0] = 0x00;
  r.bus->pending().push_back(boot);
  const std::size_t syncs_before = r.bus->log.size();
  EXPECT_EQ(hal.prepare_iteration(q0, v0), Code::kHalDeviceFault);
  EXPECT_EQ(hal.fault().error, Error::kUnexpectedBootUp);
  EXPECT_EQ(text(hal.fault()),
            "drive 2 (node 2, joint 2): boot-up during the run (the drive rebooted, or a second "
            "node answers on its id) at tick 0");
  // No SYNC 0 of the refused iteration went out.
  for (std::size_t i = syncs_before; i < r.bus->log.size(); ++i) {
    EXPECT_FALSE(r.bus->log[i].id == 0x080 && r.bus->log[i].len == 0) << "SYNC after the boot-up";
  }
  // It stays refused until a new bring-up.
  EXPECT_EQ(hal.prepare_iteration(q0, v0), Code::kHalDeviceFault);
}

TEST(Cia402Master, SilentMasterMakesTheDrivesStopByThemselves) {
  Rig r;
  Cia402Hal hal(*r.bus, r.cfg);
  JointVector t(2);
  t << 10.0, 5.0;
  run_ten_cycles(hal, t);
  if (::testing::Test::HasFatalFailure()) return;
  // The master dies: no SYNC, no RPDO, no heartbeat. The RPDO event timer (0.5 s) fires.
  r.bus->advance(400'000'000);
  EXPECT_EQ(r.vd->state(0), sim::DriveState::kOperationEnabled);
  r.bus->advance(200'000'000);
  EXPECT_EQ(r.vd->state(0), sim::DriveState::kFault);
  EXPECT_EQ(r.vd->state(1), sim::DriveState::kFault);
  EXPECT_EQ(r.vd->last_emcy(0), 0x8250);
  EXPECT_TRUE(r.vd->held());
  EXPECT_EQ(r.vd->counters().rpdo_timeouts, 2u);
}


// Fault-matrix row sigstop_sigcont in memory: a SIGSTOP takes effect on the way out of a
// syscall, so the likeliest place to be stopped is inside a send(). Stopped in the send of
// node 1's RPDO for longer than the drives' RPDO deadline: on waking no further command goes
// out (no RPDO to node 2, no SYNC), and the pause is the fault.
TEST(Cia402Master, StopInsideOneSendLetsNoFurtherCommandOut) {
  Rig r;
  Cia402Hal hal(*r.bus, r.cfg);
  JointVector t(2);
  t << 10.0, 5.0;
  run_ten_cycles(hal, t);
  if (::testing::Test::HasFatalFailure()) return;
  hal::JointState s{};
  ASSERT_EQ(hal.read_state(10, s), Code::kOk);
  bool stopped = false;
  r.bus->drop_to_drives = [&](const hal::CanFrame& f) {
    if (!stopped && f.id == 0x201) {
      stopped = true;
      r.bus->advance(600'000'000);  // 0.6 s stopped, RPDO deadline 0.5 s
    }
    return false;
  };
  const std::size_t before = r.bus->log.size();
  EXPECT_EQ(hal.write_torque(10, t), Code::kHalTimeout);
  ASSERT_TRUE(stopped);
  EXPECT_EQ(hal.fault().error, Error::kLoopStalled);
  for (std::size_t i = before; i < r.bus->log.size(); ++i) {
    const hal::CanFrame& f = r.bus->log[i];
    EXPECT_NE(f.id, 0x202u) << "a torque command to node 2 after the stop (frame " << i << ")";
    EXPECT_NE(f.id, 0x080u) << "a SYNC after the stop (frame " << i << ")";
  }
}

// Fault-matrix bring-up row in memory (HIL: tests/hil/test_fault_matrix.cpp, slow_sdo): a
// drive answering 0x6072 0.8 s late, inside the 1 s SDO timeout, is waited for, not retried.
TEST(Cia402Master, SlowSdoReplyNearTheTimeoutIsWaitedForNotRetried) {
  sim::FaultPlan f = fault(sim::InjectedFault::kSlowSdo, 2);
  f.sdo_index = 0x6072;
  f.sdo_delay_ns = 800'000'000;
  Rig r(f);
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  ASSERT_EQ(hal.activate(), Code::kOk) << text(hal.fault());
  EXPECT_EQ(hal.counters().sdo_retries, 0u);
  EXPECT_EQ(r.vd->counters().sdo_delayed, 1u);
  int requests = 0;
  for (const auto& fr : r.bus->log) {
    requests += fr.id == 0x602 && fr.len == 8 && fr.data[0] == 0x2B && fr.data[1] == 0x72 && fr.data[2] == 0x60;
  }
  EXPECT_EQ(requests, 1);
}

// Fault-matrix absurd-TPDO row in memory: one TPDO1 half a motor revolution off is refused
// as implausible before it reaches the controller, at the SYNC it belongs to.
TEST(Cia402Master, AbsurdPositionStepIsAFaultNotFeedback) {
  sim::FaultPlan f = fault(sim::InjectedFault::kAbsurdTpdo, 1);
  f.at_step = 40;
  Rig r(f);
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  ASSERT_EQ(hal.activate(), Code::kOk);
  JointVector z = JointVector::Zero(2);
  ASSERT_EQ(hal.prepare_iteration(z, z), Code::kOk);
  hal::JointState st{};
  Code c = Code::kOk;
  Tick k = 0;
  for (; k < 100 && c == Code::kOk; ++k) {
    c = hal.read_state(k, st);
    if (c == Code::kOk) c = hal.write_torque(k, z);
  }
  EXPECT_EQ(hal.fault().error, Error::kImplausibleFeedback) << text(hal.fault());
  EXPECT_EQ(hal.fault().tick, 40);
  EXPECT_EQ(hal.fault().drive, 0);
  EXPECT_NEAR(hal.fault().value, 3.14159, 1e-3);
}

}  // namespace
}  // namespace aslpd::cia402
