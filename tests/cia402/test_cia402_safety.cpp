// The master's safety policies (issue 14) against the virtual drives in memory:
//  - faults are not reset silently: a drive found in Fault at bring-up is reported with
//    0x603F, 0x1001 and the EMCYs seen, and refused before any drive is enabled, unless
//    clear_faults (then reset, a note); EMCYs of bring-up are kept as notes;
//  - the fault-reaction objects 0x605A/B/C/E and 0x1007 are configured, or verified where
//    read-only (coast refused unless coast_allowed; a sync window our timing cannot meet
//    refused);
//  - statusword bit 12 (the drive follows the target torque) is required during the run, bit
//    11 (internal limit) counted per iteration;
//  - the master-owned brake bit travels in RPDO1 and is set right after the stop frame.
#include <gtest/gtest.h>

#include <cstdio>
#include <set>
#include <string>
#include <vector>

#include "aslpd/cia402/cia402_hal.hpp"
#include "rig.hpp"

namespace aslpd::cia402 {
namespace {

using Rig = testing::Cia402Rig;
using testing::Loopback;
using testing::text;

sim::FaultPlan fault(sim::InjectedFault kind, std::uint8_t node) {
  sim::FaultPlan f{};
  f.kind = kind;
  f.node = node;
  return f;
}

std::vector<std::string> notes(const Cia402Hal& hal) {
  std::vector<std::string> out;
  char buf[256];
  for (int i = 0; i < hal.note_count(); ++i) out.emplace_back(format_note(hal.note(i), buf, sizeof buf));
  return out;
}

bool has(const std::vector<std::string>& v, const std::string& s) {
  for (const auto& x : v) {
    if (x == s) return true;
  }
  return false;
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += x + "\n";
  return s;
}

std::uint16_t sdo_index(const hal::CanFrame& f) {
  return static_cast<std::uint16_t>(f.data[1] | (f.data[2] << 8));
}

// Makes `index` read-only on `node` (emulated on the Loopback: every SDO download to it is
// answered 0x06010002, the drive never sees it; uploads reach the drive).
// With `held` >= 0 the uploads are answered on the Loopback too, with that value (a value
// fixed in the drive's firmware, which no reset communication changes).
void make_read_only(Rig& r, std::uint8_t node, std::uint16_t index, std::int64_t held = -1) {
  Loopback* bus = r.bus.get();
  r.bus->drop_to_drives = [bus, node, index, held](const hal::CanFrame& f) {
    if (f.id != 0x600u + node || f.len != 8 || sdo_index(f) != index) return false;
    if (held >= 0 && f.data[0] == 0x40) {
      hal::CanFrame a{};
      a.id = 0x580u + node;
      a.len = 8;
      const auto v = static_cast<std::uint32_t>(held);
      const std::uint8_t bytes[8] = {0x43, f.data[1], f.data[2], f.data[3],
                                     static_cast<std::uint8_t>(v & 0xFFu),
                                     static_cast<std::uint8_t>((v >> 8) & 0xFFu),
                                     static_cast<std::uint8_t>((v >> 16) & 0xFFu),
                                     static_cast<std::uint8_t>(v >> 24)};
      for (int i = 0; i < 8; ++i) a.data[static_cast<std::size_t>(i)] = bytes[i];
      bus->pending().push_back(a);
      return true;
    }
    if ((f.data[0] & 0xE0) != 0x20) return false;
    hal::CanFrame a{};
    a.id = 0x580u + node;
    a.len = 8;
    const std::uint8_t bytes[8] = {0x80, f.data[1], f.data[2], f.data[3], 0x02, 0x00, 0x01, 0x06};
    for (int i = 0; i < 8; ++i) a.data[static_cast<std::size_t>(i)] = bytes[i];
    bus->pending().push_back(a);
    return true;
  };
}

// Frames that could move the arm: any RPDO1 and any controlword write by SDO enabling it.
int enable_writes(const std::vector<hal::CanFrame>& log) {
  int n = 0;
  for (const auto& f : log) {
    if (f.id >= 0x201 && f.id <= 0x27F) ++n;
    const bool download = f.id >= 0x601 && f.id <= 0x67F && f.len == 8 && (f.data[0] & 0xE0) == 0x20;
    if (download && sdo_index(f) == 0x6040 && (f.data[4] & 0x0F) == 0x0F) ++n;
  }
  return n;
}

// Puts drive 1 into Fault (EMCY 0x2310 at step 5 of a first bring-up and run), then gives the
// rig a fresh bus log: the state a master finds after a power cycle of the PC, not the drives.
void fault_drive_1(Rig& r) {
  Cia402Hal first(*r.bus, r.cfg);
  ASSERT_EQ(first.configure(1e-3), Code::kOk);
  ASSERT_EQ(first.activate(), Code::kOk) << text(first.fault());
  JointVector q0 = JointVector::Zero(2), v0 = JointVector::Zero(2);
  ASSERT_EQ(first.prepare_iteration(q0, v0), Code::kOk);
  hal::JointState s;
  for (Tick k = 0; k < 20; ++k) {
    if (first.read_state(k, s) != Code::kOk) break;
    if (first.write_torque(k, JointVector::Zero(2)) != Code::kOk) break;
  }
  ASSERT_EQ(r.vd->state(0), sim::DriveState::kFault);
  r.bus->log.clear();
}

TEST(Cia402Safety, DriveFoundInFaultIsReportedAndRefusedBeforeAnyDriveIsEnabled) {
  // (0x1001 survives the master's reset communication: it is the live error register.)
  sim::FaultPlan f = fault(sim::InjectedFault::kFault, 1);
  f.at_step = 5;
  Rig r(f);
  fault_drive_1(r);
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  EXPECT_EQ(hal.activate(), Code::kHalDeviceFault);
  EXPECT_EQ(hal.fault().error, Error::kFaultAtBringUp);
  EXPECT_EQ(text(hal.fault()),
            std::string("drive 1 (node 1, joint 1): in fault at bring-up (statusword 0x0208): 0x603F "
                        "0x2310 (") +
                emcy_text(0x2310) +
                "), 0x1001 0x03; no EMCY seen; not reset (clear_faults: true or --clear-faults "
                "resets it)");
  EXPECT_EQ(r.vd->state(0), sim::DriveState::kFault);  // not reset
  EXPECT_EQ(enable_writes(r.bus->log), 0);              // neither drive enabled
  for (const auto& fr : r.bus->log) {                    // no fault reset (controlword bit 7)
    const bool cw = fr.id == 0x601 && fr.len == 8 && sdo_index(fr) == 0x6040;
    EXPECT_FALSE(cw && (fr.data[4] & 0x80) != 0);
  }
}

TEST(Cia402Safety, ClearFaultsResetsTheDriveFoundInFaultWithANote) {
  sim::FaultPlan f = fault(sim::InjectedFault::kFault, 1);
  f.at_step = 5;
  Rig r(f);
  fault_drive_1(r);
  r.cfg.clear_faults = true;
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  ASSERT_EQ(hal.activate(), Code::kOk) << text(hal.fault());
  EXPECT_EQ(r.vd->state(0), sim::DriveState::kOperationEnabled);
  const std::vector<std::string> n = notes(hal);
  EXPECT_TRUE(has(n, std::string("drive 1 (node 1): in fault at bring-up (0x603F 0x2310 (") +
                        emcy_text(0x2310) + "), 0x1001 0x03): reset, as clear_faults says"))
      << joined(n);
}

// An EMCY that arrives during bring-up (here: as the master reads node 2's device type) is
// kept and said as a note, not dropped.
TEST(Cia402Safety, EmcyDuringBringUpIsANote) {
  Rig r;
  Loopback* bus = r.bus.get();
  bool sent = false;
  r.bus->drop_to_drives = [bus, &sent](const hal::CanFrame& fr) {
    if (!sent && fr.id == 0x602 && sdo_index(fr) == 0x1000) {
      hal::CanFrame e{};
      e.id = 0x082;
      e.len = 8;
      e.data[0] = 0x30;  // 0x3130: a supply voltage warning, not a fault
      e.data[1] = 0x31;
      e.data[2] = 0x04;
      bus->pending().push_back(e);
      sent = true;
    }
    return false;
  };
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  ASSERT_EQ(hal.activate(), Code::kOk) << text(hal.fault());
  ASSERT_TRUE(sent);
  const std::vector<std::string> n = notes(hal);
  char want[200];
  std::snprintf(want, sizeof want, "drive 2 (node 2): EMCY 0x3130 (%s), error register 0x04, during bring-up",
                emcy_text(0x3130));
  EXPECT_TRUE(has(n, want)) << joined(n);
  EXPECT_EQ(hal.counters().bringup_emcys, 1u);
}

// 0x605A read-only: the value it holds must be one we accept. 0 lets the motor coast: refused
// naming object, value and why, unless coast_allowed.
TEST(Cia402Safety, ReadOnlyQuickStopOptionIsVerifiedAndCoastRefused) {
  for (const std::int16_t held : {std::int16_t{2}, std::int16_t{6}, std::int16_t{0}}) {
    for (const bool coast : {false, true}) {
      Rig r;
      {
        // Put the value in while the object is still writable, then make it read-only.
        Cia402Hal pre(*r.bus, r.cfg);
        ASSERT_EQ(pre.sdo_write(1, 0x605A, 0, static_cast<std::uint16_t>(held), 2), Error::kNone);
      }
      make_read_only(r, 2, 0x605A);
      r.cfg.drive[1].coast_allowed = coast;
      Cia402Hal hal(*r.bus, r.cfg);
      ASSERT_EQ(hal.configure(1e-3), Code::kOk);
      const Code c = hal.activate();
      if (held == 0 && !coast) {
        EXPECT_EQ(c, Code::kHalDeviceFault);
        EXPECT_EQ(hal.fault().error, Error::kReactionRefused);
        EXPECT_EQ(text(hal.fault()),
                  "drive 2 (node 2, joint 2): 0x605A is read-only and holds 0: refused, 0 = "
                  "disable drive function, motor free to rotate on a quick stop: an arm in "
                  "gravity falls (coast_allowed: true accepts it)");
        EXPECT_EQ(enable_writes(r.bus->log), 0);
        continue;
      }
      ASSERT_EQ(c, Code::kOk) << held << " " << text(hal.fault());
      const std::vector<std::string> n = notes(hal);
      const std::string want =
          held == 2 ? "drive 2 (node 2): 0x605A:00 (object) is read-only; it holds 2, as required"
                    : "drive 2 (node 2): 0x605A is read-only; it holds " + std::to_string(held) +
                          " (configuration 2), accepted";
      EXPECT_TRUE(has(n, want)) << joined(n);
    }
  }
}

// 0x1007 read-only: a window our timing cannot meet (shorter than the period: our RPDOs go
// out late in the cycle) refuses; one at least the period long is accepted with a note.
TEST(Cia402Safety, ReadOnlySyncWindowShorterThanThePeriodIsRefused) {
  for (const std::uint32_t held : {500u, 2000u}) {
    Rig r;
    make_read_only(r, 1, 0x1007, held);
    Cia402Hal hal(*r.bus, r.cfg);
    ASSERT_EQ(hal.configure(1e-3), Code::kOk);
    const Code c = hal.activate();
    if (held < 1000) {
      EXPECT_EQ(c, Code::kHalDeviceFault);
      EXPECT_EQ(text(hal.fault()),
                "drive 1 (node 1, joint 1): 0x1007 synchronous window is read-only and holds 500 "
                "us, shorter than the SYNC period 1000 us: the drive would discard our RPDOs, "
                "which go out late in the cycle (sync_window_us: 0 switches it off)");
      EXPECT_EQ(enable_writes(r.bus->log), 0);
    } else {
      ASSERT_EQ(c, Code::kOk) << text(hal.fault());
      EXPECT_TRUE(has(notes(hal), "drive 1 (node 1): 0x1007 is read-only; it holds 2000 "
                                  "(configuration 0), accepted"))
          << joined(notes(hal));
    }
  }
}

TEST(Cia402Safety, ConfiguredCoastOrShortSyncWindowIsRefusedAtConfigure) {
  Rig r;
  Cia402Config c = r.cfg;
  c.drive[0].quick_stop_option = 0;
  Cia402Hal a(*r.bus, c);
  EXPECT_EQ(a.configure(1e-3), Code::kHalDeviceFault);
  EXPECT_EQ(text(a.fault()),
            "drive 1 (node 1, joint 1): 0x605A configured as 0: refused, 0 = disable drive "
            "function, motor free to rotate on a quick stop: an arm in gravity falls "
            "(coast_allowed: true accepts it)");
  c.drive[0].coast_allowed = true;
  EXPECT_EQ(Cia402Hal(*r.bus, c).configure(1e-3), Code::kOk);
  c = r.cfg;
  c.drive[1].fault_reaction_option = 0;
  EXPECT_EQ(Cia402Hal(*r.bus, c).configure(1e-3), Code::kHalDeviceFault);
  c = r.cfg;
  c.drive[1].fault_reaction_option = 5;
  EXPECT_EQ(Cia402Hal(*r.bus, c).configure(1e-3), Code::kHalDeviceFault);
  c = r.cfg;
  c.drive[1].shutdown_option = -1;
  EXPECT_EQ(Cia402Hal(*r.bus, c).configure(1e-3), Code::kHalDeviceFault);
  c = r.cfg;
  c.drive[1].sync_window_us = 500;
  Cia402Hal w(*r.bus, c);
  EXPECT_EQ(w.configure(1e-3), Code::kHalDeviceFault);
  EXPECT_EQ(text(w.fault()),
            "drive 2 (node 2, joint 2): 0x1007 synchronous window configured as 500 us, shorter "
            "than the SYNC period 1000 us: the drive would discard our RPDOs, which go out late "
            "in the cycle (sync_window_us: 0 switches it off)");
  c.drive[1].sync_window_us = 1000;
  EXPECT_EQ(Cia402Hal(*r.bus, c).configure(1e-3), Code::kOk);
  c = r.cfg;
  c.follows_command_syncs = 0;
  EXPECT_EQ(Cia402Hal(*r.bus, c).configure(1e-3), Code::kConfigLimitInvalid);
}

// What bring-up writes: 0x605A from quick_stop_option, 0x605B/0x605C 1, 0x605E 2, 0x1007 0.
TEST(Cia402Safety, FaultReactionObjectsAreWrittenWithTheSafeDefaults) {
  Rig r;
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  ASSERT_EQ(hal.activate(), Code::kOk) << text(hal.fault());
  for (std::uint32_t node = 1; node <= 2; ++node) {
    std::set<std::uint16_t> seen;
    for (const auto& fr : r.bus->log) {
      if (fr.id != 0x600 + node || fr.len != 8 || (fr.data[0] & 0xE0) != 0x20) continue;
      const std::uint16_t i = sdo_index(fr);
      const std::uint32_t v = static_cast<std::uint32_t>(fr.data[4]) | (static_cast<std::uint32_t>(fr.data[5]) << 8);
      const std::uint32_t want = i == 0x605B || i == 0x605C ? 1u : i == 0x1007 ? 0u : 2u;
      if (i == 0x605A || i == 0x605B || i == 0x605C || i == 0x605E || i == 0x1007) {
        EXPECT_EQ(v, want) << "node " << node << " 0x" << std::hex << i;
      }
      seen.insert(i);
    }
    for (const int i : {0x605A, 0x605B, 0x605C, 0x605E, 0x1007}) {
      EXPECT_EQ(seen.count(static_cast<std::uint16_t>(i)), 1u) << "node " << node << " 0x" << std::hex << i;
    }
  }
}

// Rewrites every statusword node sends (TPDO2 and SDO replies of 0x6041): bits in `clear`
// cleared, bits in `set` set, once `from_sync` SYNCs have gone out (counted on the bus).
void rewrite_statusword(Rig& r, std::uint8_t node, std::uint16_t clear, std::uint16_t set,
                        int from_sync = 0) {
  Loopback* bus = r.bus.get();
  r.bus->drop_from_drives = [bus, node, clear, set, from_sync](const hal::CanFrame& f) {
    int syncs = 0;
    for (const auto& x : bus->log) syncs += x.id == 0x080 ? 1 : 0;
    if (syncs < from_sync) return false;
    const bool tpdo2 = f.id == 0x280u + node && f.len == 2;
    const bool sdo = f.id == 0x580u + node && f.len == 8 && (f.data[0] & 0xE0) == 0x40 &&
                     f.data[1] == 0x41 && f.data[2] == 0x60;
    if (!tpdo2 && !sdo) return false;
    hal::CanFrame g = f;
    const std::size_t at = tpdo2 ? 0 : 4;
    auto sw = static_cast<std::uint16_t>(g.data[at] | (g.data[at + 1] << 8));
    sw = static_cast<std::uint16_t>((sw & ~clear) | set);
    g.data[at] = static_cast<std::uint8_t>(sw & 0xFFu);
    g.data[at + 1] = static_cast<std::uint8_t>(sw >> 8);
    bus->pending().push_back(g);
    return true;  // the original is dropped, the rewritten one delivered
  };
}

// Runs up to `ticks` ticks of one iteration; the tick at which read_state failed (-1: none).
Tick run_ticks(Cia402Hal& hal, Tick ticks) {
  JointVector q0 = JointVector::Zero(2), v0 = JointVector::Zero(2);
  EXPECT_EQ(hal.prepare_iteration(q0, v0), Code::kOk) << text(hal.fault());
  hal::JointState s;
  for (Tick k = 0; k < ticks; ++k) {
    if (hal.read_state(k, s) != Code::kOk) return k;
    EXPECT_EQ(hal.write_torque(k, JointVector::Zero(2)), Code::kOk) << text(hal.fault());
  }
  return -1;
}

// Statusword bit 12 = 0 in operation enabled: the drive ignores the target torque. A fault at
// SYNC follows_command_syncs (here 5), named; none with follows_command_bit: false.
TEST(Cia402Safety, DriveIgnoringTheTargetTorqueIsARunFaultWithinTheBound) {
  for (const bool implemented : {true, false}) {
    Rig r;
    r.cfg.drive[1].follows_command_bit = implemented;
    rewrite_statusword(r, 2, 0x1000, 0);
    Cia402Hal hal(*r.bus, r.cfg);
    ASSERT_EQ(hal.configure(1e-3), Code::kOk);
    ASSERT_EQ(hal.activate(), Code::kOk) << text(hal.fault());
    const Tick at = run_ticks(hal, 50);
    if (!implemented) {
      EXPECT_EQ(at, -1) << text(hal.fault());
      continue;
    }
    EXPECT_EQ(at, 5);
    EXPECT_EQ(hal.fault().error, Error::kTorqueIgnored);
    EXPECT_EQ(text(hal.fault()),
              "drive 2 (node 2, joint 2): drive 2 ignores the target torque (statusword bit 12 = "
              "0, statusword 0x0237) at tick 5; follows_command_bit: false if the drive does not "
              "implement the bit");
  }
}

// Set at first, then dropped: a fault at once, not after the bound.
TEST(Cia402Safety, TargetTorqueBitDroppedMidRunIsAFaultAtOnce) {
  Rig r;
  r.cfg.statusword_cyclic = true;  // the statusword every SYNC, so the drop is seen at its tick
  r.cfg.max_bus_load = 0.8;        // 665 bits per cycle
  rewrite_statusword(r, 1, 0x1000, 0, 20);
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  ASSERT_EQ(hal.activate(), Code::kOk) << text(hal.fault());
  const Tick at = run_ticks(hal, 50);
  EXPECT_GE(at, 19);
  EXPECT_LE(at, 21);
  EXPECT_EQ(hal.fault().error, Error::kTorqueIgnored);
  EXPECT_NE(text(hal.fault()).find("after it was set"), std::string::npos) << text(hal.fault());
}

// Bit 11 (internal limit active) is counted per drive and iteration, not a fault.
TEST(Cia402Safety, InternalLimitBitIsCountedPerIterationAndDrive) {
  Rig r;
  r.cfg.statusword_cyclic = true;
  r.cfg.max_bus_load = 0.8;
  rewrite_statusword(r, 2, 0, 0x0800, 11);  // from the 11th SYNC on
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  ASSERT_EQ(hal.activate(), Code::kOk) << text(hal.fault());
  EXPECT_EQ(run_ticks(hal, 40), -1) << text(hal.fault());
  EXPECT_EQ(hal.limit_ticks(0), 0);
  // SYNC 11 is tick 10's (the first SYNC is tick 0's): ticks 10..39, one SYNC's delay aside.
  EXPECT_GE(hal.limit_ticks(1), 29);
  EXPECT_LE(hal.limit_ticks(1), 30);
  EXPECT_EQ(run_ticks(hal, 10), -1) << text(hal.fault());
  EXPECT_EQ(hal.limit_ticks(1), 10);  // per iteration: counted anew
}

// brake_control: RPDO1 carries 0x60FE:01 as its third entry (released, 0, during the run);
// in the safe stop the stop frames and their SYNC go out first, then the brake bit in the
// same RPDOs and a SYNC, and no SDO to 0x60FE (or anything) comes before the stop frames.
TEST(Cia402Safety, MasterBrakeBitTravelsInRpdo1AfterTheStopFrameAndItsSync) {
  Rig r;
  for (int d = 0; d < 2; ++d) r.cfg.drive[d].brake_control = true;
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  ASSERT_EQ(hal.activate(), Code::kOk) << text(hal.fault());
  for (int d = 0; d < 2; ++d) {
    const PdoPlan& p = hal.pdo_plan(d);
    EXPECT_EQ(p.rpdo.count, 3);
    EXPECT_EQ(p.rpdo.bytes, 8);
    EXPECT_EQ(p.brake.pdo, 0);
    EXPECT_EQ(p.brake.bit, 32);
  }
  // Two drives at 1 kHz, statusword event-driven (the rig's layout): the brake entry costs 40
  // bits per drive and cycle.
  std::printf("bus with the brake in RPDO1: %d bits per cycle, %.1f %% at 1 kHz\n",
              hal.bus_load().bits_per_cycle, 100.0 * hal.bus_load().load);
  JointVector q0(2), v0(2), t(2);
  q0 << 0.0, 1.0;
  v0 << 0.0, 0.0;
  ASSERT_EQ(hal.prepare_iteration(q0, v0), Code::kOk);
  hal::JointState s{};
  for (Tick k = 0; k < 10; ++k) {
    ASSERT_EQ(hal.read_state(k, s), Code::kOk) << text(hal.fault());
    t << 100.0, 6.0;
    ASSERT_EQ(hal.write_torque(k, t), Code::kOk);
  }
  for (std::size_t i = 0; i < r.bus->log.size(); ++i) {
    const auto& fr = r.bus->log[i];
    if (fr.id == 0x201 || fr.id == 0x202) {
      ASSERT_EQ(fr.len, 8);
      EXPECT_EQ(fr.data[4] & 1, 0) << "brake bit set during the run";
    }
  }
  const std::size_t before = r.bus->log.size();
  (void)hal.request_safe_stop(FaultDetail{Code::kErrorBound, 10, 0, 0.0});
  const auto& log = r.bus->log;
  // Master frames only, in order, from the stop on.
  std::vector<std::size_t> mine;
  for (std::size_t i = before; i < log.size(); ++i) {
    const auto id = log[i].id;
    if (id == 0x080 || (id >= 0x201 && id <= 0x202) || (id >= 0x601 && id <= 0x602)) mine.push_back(i);
  }
  ASSERT_GE(mine.size(), 6u);
  for (int j = 0; j < 2; ++j) {
    const auto& fr = log[mine[static_cast<std::size_t>(j)]];
    EXPECT_EQ(fr.id, 0x201u + static_cast<unsigned>(j)) << "the stop frames first, no SDO before them";
    EXPECT_EQ(fr.data[0], 0x02);      // quick stop
    EXPECT_EQ(fr.data[4] & 1, 0);     // the stop frame itself as during the run
  }
  EXPECT_EQ(log[mine[2]].id, 0x080u);  // its SYNC
  for (int j = 0; j < 2; ++j) {
    const auto& fr = log[mine[3 + static_cast<std::size_t>(j)]];
    EXPECT_EQ(fr.id, 0x201u + static_cast<unsigned>(j));
    EXPECT_EQ(fr.data[0], 0x02);
    EXPECT_EQ(fr.data[4] & 1, 1) << "then the brake bit";
  }
  EXPECT_EQ(log[mine[5]].id, 0x080u);
}

// A drive that refuses 0x60FE:01 as RPDO1's third entry (0x06040041, "object cannot be
// mapped to the PDO"): with brake_control refused naming the entry and the abort, before any
// drive is enabled; its brake is never half the master's.
TEST(Cia402Safety, BrakeEntryTheDriveCannotMapIsRefusedClearly) {
  Rig r;
  for (int d = 0; d < 2; ++d) r.cfg.drive[d].brake_control = true;
  Loopback* bus = r.bus.get();
  r.bus->drop_to_drives = [bus](const hal::CanFrame& f) {
    if (f.id != 0x602 || f.len != 8 || sdo_index(f) != 0x1600 || f.data[3] != 3 ||
        (f.data[0] & 0xE0) != 0x20) {
      return false;
    }
    hal::CanFrame a{};
    a.id = 0x582;
    a.len = 8;
    const std::uint8_t bytes[8] = {0x80, 0x00, 0x16, 0x03, 0x41, 0x00, 0x04, 0x06};
    for (int i = 0; i < 8; ++i) a.data[static_cast<std::size_t>(i)] = bytes[i];
    bus->pending().push_back(a);
    return true;
  };
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  EXPECT_EQ(hal.activate(), Code::kHalDeviceFault);
  EXPECT_EQ(hal.fault().error, Error::kBrakeNotMappable);
  EXPECT_EQ(text(hal.fault()),
            std::string("drive 2 (node 2, joint 2): brake_control: RPDO1 cannot carry 0x60FE:01 "
                        "(digital outputs) as its third entry (") +
                abort_text(0x06040041) + "); brake control: false leaves the brake to the drive");
  EXPECT_EQ(enable_writes(r.bus->log), 0);
}

// A killed master (the HAL is simply not called again; only the drives' time runs, 1 ms at
// a time): each drive's RPDO deadline (0x1400:5, 0.5 s here) or heartbeat consumer (0x1016,
// 1 s) fires, its abort-connection reaction takes the power stage off, and its brake is
// applied within the heartbeat-consumer time plus its reaction, whoever owns the brake; the
// arm was never unheld (brake_drops).
TEST(Cia402Safety, KilledMasterLeavesTheBrakeAppliedWithinTheHeartbeatConsumerTime) {
  for (const bool master_brake : {false, true}) {
    Rig r;
    for (int d = 0; d < 2; ++d) r.cfg.drive[d].brake_control = master_brake;
    Cia402Hal hal(*r.bus, r.cfg);
    ASSERT_EQ(hal.configure(1e-3), Code::kOk);
    ASSERT_EQ(hal.activate(), Code::kOk) << text(hal.fault());
    ASSERT_EQ(run_ticks(hal, 20), -1) << text(hal.fault());
    for (int d = 0; d < 2; ++d) ASSERT_FALSE(r.vd->brake_applied(d)) << d;  // released while running
    const std::int64_t killed_ns = r.bus->now_ns();
    const auto bound_ns = static_cast<std::int64_t>((r.cfg.master_heartbeat_timeout_s + 2e-3) * 1e9);
    for (int ms = 0; ms < 1500; ++ms) r.bus->advance(1'000'000);
    for (int d = 0; d < 2; ++d) {
      EXPECT_TRUE(r.vd->brake_applied(d)) << "master brake " << master_brake << " drive " << d;
      const std::int64_t after_ns = r.vd->brake_applied_ns(d) - killed_ns;
      EXPECT_GT(after_ns, 0) << master_brake << " " << d;
      EXPECT_LE(after_ns, bound_ns) << master_brake << " " << d;
      EXPECT_EQ(r.vd->brake_drops(d), 0u) << master_brake << " " << d;
      std::printf("master brake %d, drive %d: brake applied %.3f s after the master's last frame\n",
                  master_brake ? 1 : 0, d + 1, 1e-9 * static_cast<double>(after_ns));
    }
  }
}

}  // namespace
}  // namespace aslpd::cia402
