// The master against drives that are not our own (issue 14): objects CiA 402 leaves optional
// absent, read-only ones, and a drive whose scale differs from the configuration. The drives
// are the virtual ones (sim/virtual_drives) in memory; an object "absent" on a drive is
// emulated on the Loopback (the drive never sees the request; it answers 0x06020000 to reads
// and writes alike, as an independently written drive without the object does), a
// read-only one through the FaultPlan's kSdoAbort (which aborts writes only).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>
#include <string>
#include <vector>

#include "aslpd/cia402/cia402_hal.hpp"
#include "aslpd/cia402/pdo_plan.hpp"
#include "rig.hpp"

namespace aslpd::cia402 {
namespace {

using Rig = testing::Cia402Rig;
using testing::Loopback;
using testing::text;

std::uint16_t sdo_index(const hal::CanFrame& f) {
  return static_cast<std::uint16_t>(f.data[1] | (f.data[2] << 8));
}
bool is_download(const hal::CanFrame& f) {
  return f.len == 8 && (f.data[0] == 0x23 || f.data[0] == 0x27 || f.data[0] == 0x2B || f.data[0] == 0x2F);
}
std::uint32_t sdo_value(const hal::CanFrame& f) {
  return static_cast<std::uint32_t>(f.data[4]) | (static_cast<std::uint32_t>(f.data[5]) << 8) |
         (static_cast<std::uint32_t>(f.data[6]) << 16) | (static_cast<std::uint32_t>(f.data[7]) << 24);
}

// Makes `indices` absent on `node`: every SDO request to them is answered 0x06020000.
void make_absent(Rig& r, std::uint8_t node, std::set<std::uint16_t> indices) {
  Loopback* bus = r.bus.get();
  r.bus->drop_to_drives = [bus, node, indices](const hal::CanFrame& f) {
    if (f.id != 0x600u + node || f.len != 8 || indices.count(sdo_index(f)) == 0) return false;
    hal::CanFrame a{};
    a.id = 0x580u + node;
    a.len = 8;
    const std::uint8_t bytes[8] = {0x80, f.data[1], f.data[2], f.data[3], 0x00, 0x00, 0x02, 0x06};
    for (int i = 0; i < 8; ++i) a.data[static_cast<std::size_t>(i)] = bytes[i];
    bus->pending().push_back(a);
    return true;
  };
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

// Nothing that carries or enables a torque, nor any configuration, reached a drive: no RPDO,
// no SDO write to 0x6071 / 0x6072, no "enable operation", no PDO set-up.
void expect_nothing_at_an_unconfirmed_scale(const Rig& r) {
  for (const auto& f : r.bus->log) {
    const std::uint32_t fn = f.id & 0x780u;
    EXPECT_FALSE(fn == 0x200 || fn == 0x300 || fn == 0x400 || fn == 0x500) << "RPDO 0x" << std::hex << f.id;
    if (fn == 0x600 && is_download(f)) {
      const std::uint16_t i = sdo_index(f);
      EXPECT_NE(i, 0x6071) << "target torque written";
      EXPECT_NE(i, 0x6072) << "max torque written";
      EXPECT_FALSE(i == 0x6040 && sdo_value(f) == 0x0F) << "enable operation";
      EXPECT_FALSE(i >= 0x1400 && i < 0x1C00) << "PDO configured: 0x" << std::hex << i;
    }
  }
}

Code bring_up(Cia402Hal& hal, double period_s = 1e-3) {
  EXPECT_EQ(hal.configure(period_s), Code::kOk) << text(hal.fault());
  return hal.activate();
}

TEST(Cia402Interop, RatedTorqueTwentyTimesSmallerIsRefusedBeforeAnyTorque) {
  Rig r;
  r.vcfg.drive[1].rated_torque_mNm = 10000;  // 1/20 of the configuration's 200000
  r.rebuild();
  Cia402Hal hal(*r.bus, r.cfg);
  EXPECT_EQ(bring_up(hal), Code::kHalDeviceFault);
  EXPECT_EQ(hal.fault().error, Error::kScaleMismatch);
  EXPECT_EQ(text(hal.fault()),
            "drive 2 (node 2, joint 2): 0x6076 rated torque: drive 10000 mN m, configuration "
            "200000 mN m (differs by more than 0.1 %; put the drive's value in the "
            "configuration, or scale_from_drive: true)");
  expect_nothing_at_an_unconfirmed_scale(r);
  EXPECT_NE(r.vd->state(1), sim::DriveState::kOperationEnabled);
}

TEST(Cia402Interop, RatedTorqueTwentyTimesLargerIsRefusedBeforeAnyTorque) {
  Rig r;
  r.vcfg.drive[0].rated_torque_mNm = 4000000;
  r.rebuild();
  Cia402Hal hal(*r.bus, r.cfg);
  EXPECT_EQ(bring_up(hal), Code::kHalDeviceFault);
  EXPECT_EQ(hal.fault().error, Error::kScaleMismatch);
  EXPECT_NE(text(hal.fault()).find("drive 1 (node 1, joint 1): 0x6076 rated torque: drive 4000000 "
                                   "mN m, configuration 200000 mN m"),
            std::string::npos)
      << text(hal.fault());
  expect_nothing_at_an_unconfirmed_scale(r);
}

TEST(Cia402Interop, WithinATenthOfAPercentIsTheSameScale) {
  Rig r;
  r.vcfg.drive[0].rated_torque_mNm = 200150;  // 0.075 %
  r.rebuild();
  Cia402Hal hal(*r.bus, r.cfg);
  EXPECT_EQ(bring_up(hal), Code::kOk) << text(hal.fault());
}

TEST(Cia402Interop, EncoderIncrementsMismatchIsRefused) {
  Rig r;
  r.vcfg.drive[0].encoder_increments = 4096;
  r.rebuild();
  Cia402Hal hal(*r.bus, r.cfg);
  EXPECT_EQ(bring_up(hal), Code::kHalDeviceFault);
  EXPECT_EQ(hal.fault().error, Error::kScaleMismatch);
  EXPECT_NE(text(hal.fault()).find("0x608F position encoder resolution: drive 4096 increments per "
                                   "motor rev, configuration 1048576 increments per motor rev"),
            std::string::npos)
      << text(hal.fault());
  expect_nothing_at_an_unconfirmed_scale(r);
}

TEST(Cia402Interop, GearMismatchIsRefusedAndAnEqualRatioAccepted) {
  {
    Rig r;
    r.vcfg.drive[1].gear_motor_revs = 50;
    r.rebuild();
    Cia402Hal hal(*r.bus, r.cfg);
    EXPECT_EQ(bring_up(hal), Code::kHalDeviceFault);
    EXPECT_EQ(hal.fault().error, Error::kScaleMismatch);
    EXPECT_NE(text(hal.fault()).find("drive 2 (node 2, joint 2): 0x6091 gear ratio: drive 50 motor "
                                     "revs per shaft rev, configuration 1 motor revs per shaft rev"),
              std::string::npos)
        << text(hal.fault());
    expect_nothing_at_an_unconfirmed_scale(r);
  }
  {
    Rig r;  // 100:2 on the drive is the configuration's 50
    r.vcfg.drive[1].gear_motor_revs = 100;
    r.vcfg.drive[1].gear_shaft_revs = 2;
    r.rebuild();
    r.cfg.drive[1].scale.gear_ratio = 50.0;
    r.cfg.drive[1].max_torque_Nm = 5000.0;  // a joint-side limit that fits 0x6072 at gear 50
    Cia402Hal hal(*r.bus, r.cfg);
    EXPECT_EQ(bring_up(hal), Code::kOk) << text(hal.fault());
  }
}

TEST(Cia402Interop, ScaleFromTheDriveUsesItsRatedTorqueForEveryCommand) {
  Rig r;
  r.vcfg.drive[0].rated_torque_mNm = 10000;
  r.vcfg.drive[1].rated_torque_mNm = 10000;
  r.rebuild();
  for (int i = 0; i < 2; ++i) {
    r.cfg.drive[i].scale_from_drive = true;
    r.cfg.drive[i].max_torque_Nm = 300.0;  // 30000 per mille of 10 N m: fits 0x6072
  }
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(bring_up(hal), Code::kOk) << text(hal.fault());
  EXPECT_EQ(hal.config().drive[0].scale.rated_torque_mNm, 10000.0);
  const std::vector<std::string> n = notes(hal);
  EXPECT_TRUE(has(n, "drive 1 (node 1): scale from the drive: 0x6076 10000 mN m (configuration said 200000)"));
  EXPECT_TRUE(has(n, "drive 2 (node 2): scale from the drive: 0x6076 10000 mN m (configuration said 200000)"));
  // 0x6072 at the drive's scale: 300 N m / 10 mN m per mille.
  bool limit_seen = false;
  for (const auto& f : r.bus->log) {
    if (f.id == 0x601 && is_download(f) && sdo_index(f) == 0x6072) {
      limit_seen = true;
      EXPECT_EQ(sdo_value(f), 30000u);
    }
  }
  EXPECT_TRUE(limit_seen);
  // A commanded 10 N m reaches the drive as 1000 per mille (at the configuration's scale it
  // would have been 50: a twentieth of the torque).
  JointVector q0 = JointVector::Zero(2), qd0 = JointVector::Zero(2);
  ASSERT_EQ(hal.prepare_iteration(q0, qd0), Code::kOk) << text(hal.fault());
  hal::JointState s;
  ASSERT_EQ(hal.read_state(0, s), Code::kOk) << text(hal.fault());
  JointVector t(2);
  t << 10.0, -2.5;
  ASSERT_EQ(hal.write_torque(0, t), Code::kOk) << text(hal.fault());
  std::int16_t pm[2] = {0, 0};
  for (const auto& f : r.bus->log) {
    for (int i = 0; i < 2; ++i) {
      if (f.id == 0x201u + static_cast<unsigned>(i) && f.len == 4) {
        pm[i] = static_cast<std::int16_t>(f.data[2] | (f.data[3] << 8));
      }
    }
  }
  EXPECT_EQ(pm[0], 1000);
  EXPECT_EQ(pm[1], -250);
  ASSERT_EQ(hal.deactivate(), Code::kOk);
}

TEST(Cia402Interop, ScaleFromTheDriveStillRefusesALimitTheDriveCannotCarry) {
  Rig r;
  r.vcfg.drive[0].rated_torque_mNm = 10000;
  r.rebuild();
  r.cfg.drive[0].scale_from_drive = true;  // max_torque 1000 N m = 100000 per mille: no
  Cia402Hal hal(*r.bus, r.cfg);
  EXPECT_EQ(bring_up(hal), Code::kConfigLimitInvalid);
  EXPECT_EQ(hal.fault().error, Error::kConfigLimit);
  expect_nothing_at_an_unconfirmed_scale(r);
}

TEST(Cia402Interop, ResetCommunicationGoesToEachOfOurNodesNeverToAll) {
  Rig r;
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(bring_up(hal), Code::kOk) << text(hal.fault());
  std::vector<int> targets;
  for (const auto& f : r.bus->log) {
    if (f.id == 0x000 && f.len == 2 && f.data[0] == 0x82) targets.push_back(f.data[1]);
  }
  EXPECT_EQ(targets, (std::vector<int>{1, 2}));
}

TEST(Cia402Interop, APeriodTheInterpolationObjectCannotEncodeIsRefusedAtConfigure) {
  Rig r;
  Cia402Hal hal(*r.bus, r.cfg);
  const std::size_t before = r.bus->log.size();
  EXPECT_EQ(hal.configure(333e-6), Code::kConfigRate);
  EXPECT_EQ(hal.fault().error, Error::kConfigPeriod);
  EXPECT_EQ(text(hal.fault()),
            "SYNC period 333 us cannot be written to 0x60C2 exactly (mantissa 1..255 times a "
            "power of ten); it is refused, not rounded");
  EXPECT_EQ(r.bus->log.size(), before);  // no bus traffic
  EXPECT_EQ(hal.configure(2.5e-3), Code::kOk);  // 250 x 10^-5 s
  EXPECT_EQ(hal.configure(1e-3), Code::kOk);
}

TEST(Cia402Interop, ReadOnlyInterpolationPeriodIsVerifiedByReadBack) {
  sim::FaultPlan f{};
  f.kind = sim::InjectedFault::kSdoAbort;
  f.node = 2;
  f.sdo_index = 0x60C2;
  f.abort_code = 0x06010002;  // read-only; the drive holds 1 x 10^-3 s
  {
    Rig r(f);
    Cia402Hal hal(*r.bus, r.cfg);
    ASSERT_EQ(bring_up(hal, 1e-3), Code::kOk) << text(hal.fault());
    const std::vector<std::string> n = notes(hal);
    EXPECT_EQ(n, (std::vector<std::string>{"drive 2 (node 2): 0x60C2 (interpolation time period) "
                                           "is read-only; it holds 1000 us, the SYNC period"}));
  }
  {
    Rig r(f);
    Cia402Hal hal(*r.bus, r.cfg);
    EXPECT_EQ(bring_up(hal, 2e-3), Code::kHalDeviceFault);
    EXPECT_EQ(hal.fault().error, Error::kReadOnlyMismatch);
    EXPECT_EQ(text(hal.fault()),
              "drive 2 (node 2, joint 2): 0x60C2 (interpolation time period) is read-only and "
              "holds 1000 us, not the 2000 us of the SYNC period");
  }
}

TEST(Cia402Interop, MinimalPdosAndAbsentOptionalObjectsAreSkippedWithANoteEach) {
  Rig r;
  make_absent(r, 2, {0x1401, 0x1402, 0x1403, 0x1802, 0x1803, 0x1006, 0x6080, 0x607F, 0x6007});
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(bring_up(hal), Code::kOk) << text(hal.fault());
  const std::vector<std::string> want = {
      "drive 2 (node 2): 0x1401 absent (optional): unused PDO, nothing to invalidate",
      "drive 2 (node 2): 0x1402 absent (optional): unused PDO, nothing to invalidate",
      "drive 2 (node 2): 0x1802 absent (optional): unused PDO, nothing to invalidate",
      "drive 2 (node 2): 0x1403 absent (optional): unused PDO, nothing to invalidate",
      "drive 2 (node 2): 0x1803 absent (optional): unused PDO, nothing to invalidate",
      "drive 2 (node 2): 0x1006 absent (optional): the drive is not told the SYNC period",
      "drive 2 (node 2): 0x6080 absent (optional): max speed not set",
      "drive 2 (node 2): 0x6007 absent (optional): the drive's own reaction to a lost master applies",
  };
  EXPECT_EQ(notes(hal), want);  // each once, none for drive 1
  // Only what exists was invalidated.
  for (const auto& fr : r.bus->log) {
    if (fr.id == 0x602 && is_download(fr)) {
      const std::uint16_t i = sdo_index(fr);
      EXPECT_FALSE(i == 0x1401 || i == 0x1402 || i == 0x1403 || i == 0x1802 || i == 0x1803) << std::hex << i;
    }
  }
  // And the loop runs on RPDO1, TPDO1 and TPDO2 alone.
  JointVector q0 = JointVector::Zero(2), qd0 = JointVector::Zero(2);
  ASSERT_EQ(hal.prepare_iteration(q0, qd0), Code::kOk) << text(hal.fault());
  hal::JointState s;
  for (Tick k = 0; k < 5; ++k) {
    ASSERT_EQ(hal.read_state(k, s), Code::kOk) << text(hal.fault());
    ASSERT_EQ(hal.write_torque(k, JointVector::Zero(2)), Code::kOk) << text(hal.fault());
  }
  ASSERT_EQ(hal.deactivate(), Code::kOk);
  // A second bring-up says the same again, once.
  ASSERT_EQ(hal.activate(), Code::kOk) << text(hal.fault());
  EXPECT_EQ(notes(hal), want);
}

TEST(Cia402Interop, UnusedPdoThatRefusesTheWriteAsAbsentIsSkipped) {
  sim::FaultPlan f{};
  f.kind = sim::InjectedFault::kSdoAbort;
  f.node = 1;
  f.sdo_index = 0x1403;
  f.abort_code = 0x06020000;
  Rig r(f);
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(bring_up(hal), Code::kOk) << text(hal.fault());
  EXPECT_EQ(notes(hal), (std::vector<std::string>{
                            "drive 1 (node 1): 0x1403 absent (optional): unused PDO, nothing to invalidate"}));
}

TEST(Cia402Interop, MaxSpeedFallsBackToTheMaxProfileVelocity) {
  Rig r;
  make_absent(r, 1, {0x6080});
  // 0x607F exists on this drive: answer its write (the virtual drives have none).
  Loopback* bus = r.bus.get();
  auto absent = r.bus->drop_to_drives;
  std::uint32_t written = 0;
  r.bus->drop_to_drives = [bus, absent, &written](const hal::CanFrame& fr) {
    if (fr.id == 0x601 && is_download(fr) && sdo_index(fr) == 0x607F) {
      written = sdo_value(fr);
      hal::CanFrame ok{};
      ok.id = 0x581;
      ok.len = 8;
      ok.data[0] = 0x60;
      ok.data[1] = fr.data[1];
      ok.data[2] = fr.data[2];
      ok.data[3] = fr.data[3];
      bus->pending().push_back(ok);
      return true;
    }
    return absent(fr);
  };
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(bring_up(hal), Code::kOk) << text(hal.fault());
  // 50 rad/s joint, gear 1: 7.96 motor rev/s in 0x606C units (2^20 per rev/s), rounded up.
  const auto want = static_cast<std::uint32_t>(std::ceil(50.0 / (2.0 * std::numbers::pi) * 1048576.0));
  EXPECT_EQ(written, want);
  EXPECT_EQ(notes(hal), (std::vector<std::string>{
                            "drive 1 (node 1): 0x6080 absent (optional): max speed set as 0x607F "
                            "(max profile velocity) = " + std::to_string(want) + " velocity units"}));
}

TEST(Cia402Interop, RequiredObjectsAbsentRefuseBeforeThePowerStage) {
  struct Case {
    std::uint16_t index;
    std::string text;
  };
  const Case cases[] = {
      {0x6076, "drive 2 (node 2, joint 2): 0x6076:00 (rated torque) absent (abort 0x06020000): "
               "required, every torque command is in per mille of it"},
      {0x608F, "drive 2 (node 2, joint 2): 0x608F:01 (position encoder resolution) absent (abort "
               "0x06020000): required, the position scale cannot be confirmed without it"},
      {0x1400, "drive 2 (node 2, joint 2): 0x1400:01 (RPDO1) absent (abort 0x06020000): required, "
               "it carries the controlword and the target torque every SYNC"},
      {0x1800, "drive 2 (node 2, joint 2): 0x1800:01 (TPDO1) absent (abort 0x06020000): required, "
               "it carries position and velocity every SYNC"},
      {0x1801, "drive 2 (node 2, joint 2): 0x1801:01 (TPDO2) absent (abort 0x06020000): required, "
               "it carries the statusword the run is supervised by"},
  };
  for (const Case& c : cases) {
    Rig r;
    make_absent(r, 2, {c.index});
    Cia402Hal hal(*r.bus, r.cfg);
    EXPECT_EQ(bring_up(hal), Code::kHalDeviceFault) << std::hex << c.index;
    EXPECT_EQ(hal.fault().error, Error::kRequiredObjectAbsent);
    EXPECT_EQ(text(hal.fault()), c.text);
    expect_nothing_at_an_unconfirmed_scale(r);
    for (int i = 0; i < 2; ++i) EXPECT_NE(r.vd->state(i), sim::DriveState::kOperationEnabled);
  }
}

TEST(Cia402Interop, AbsentGearIsOneToOne) {
  {
    Rig r;
    make_absent(r, 1, {0x6091});
    Cia402Hal hal(*r.bus, r.cfg);
    ASSERT_EQ(bring_up(hal), Code::kOk) << text(hal.fault());
    EXPECT_EQ(notes(hal), (std::vector<std::string>{
                              "drive 1 (node 1): 0x6091 absent (optional): the CiA 402 default 1:1 applies"}));
  }
  {
    Rig r;
    make_absent(r, 1, {0x6091});
    r.cfg.drive[0].scale.gear_ratio = 50.0;
    r.cfg.drive[0].max_torque_Nm = 5000.0;
    Cia402Hal hal(*r.bus, r.cfg);
    EXPECT_EQ(bring_up(hal), Code::kHalDeviceFault);
    EXPECT_EQ(hal.fault().error, Error::kScaleMismatch);
    EXPECT_EQ(text(hal.fault()),
              "drive 1 (node 1, joint 1): 0x6091 gear ratio: drive has none (the CiA 402 default "
              "1 applies), configuration 50 motor revs per shaft rev (put gear_ratio 1 in the "
              "configuration, or scale_from_drive: true)");
    expect_nothing_at_an_unconfirmed_scale(r);
  }
}

// ---- PDO plan (pdo_plan.hpp): the layout the drive holds, followed by bit offset ----

hal::CanFrame frame_of(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) {
  hal::CanFrame f{};
  f.id = id;
  f.len = static_cast<std::uint8_t>(bytes.size());
  std::size_t i = 0;
  for (const std::uint8_t b : bytes) f.data[i++] = b;
  return f;
}

TEST(PdoPlan, OurOwnLayoutGivesTheBytesOfTheFixedEncoders) {
  const PdoPlan p = default_plan(3, false);
  const hal::CanFrame a = encode_rpdo(p, 0x000F, -1234);
  const hal::CanFrame b = rpdo1(3, 0x000F, -1234);
  ASSERT_EQ(a.id, b.id);
  ASSERT_EQ(a.len, b.len);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(a.data[static_cast<std::size_t>(i)], b.data[static_cast<std::size_t>(i)]) << i;
  const hal::CanFrame t = frame_of(0x183, {0x78, 0x56, 0x34, 0x12, 0xFE, 0xFF, 0xFF, 0xFF});
  ASSERT_EQ(tpdo_of(p, t), 0);
  TpdoValues v{};
  ASSERT_EQ(decode_tpdo(p, 0, t, v), Parse::kOk);
  Tpdo1 w{};
  ASSERT_EQ(parse_tpdo1(t, 3, w), Parse::kOk);
  EXPECT_EQ(v.position, w.position);
  EXPECT_EQ(v.velocity, w.velocity);
  EXPECT_TRUE(v.has_feedback && v.has_velocity && !v.has_statusword);
  const hal::CanFrame sw = frame_of(0x283, {0x37, 0x12});
  ASSERT_EQ(tpdo_of(p, sw), 1);
  ASSERT_EQ(decode_tpdo(p, 1, sw, v), Parse::kOk);
  EXPECT_TRUE(v.has_statusword);
  EXPECT_EQ(v.statusword, 0x1237);
  EXPECT_FALSE(p.statusword_every_sync);
  // The bus load from default plans is configure()'s.
  const PdoPlan plans[2] = {default_plan(1, true), default_plan(2, true)};
  EXPECT_EQ(plan_bus_load(plans, 2, 1e-3, 1e6, 0.1).bits_per_cycle, bus_load(2, true, 1e-3, 1e6, 0.1).bits_per_cycle);
  EXPECT_DOUBLE_EQ(plan_bus_load(plans, 2, 1e-3, 1e6, 0.1).load, bus_load(2, true, 1e-3, 1e6, 0.1).load);
}

// Another order, an extra entry and a COB-ID that is not the default (0x1A5 / 0x305 for
// node 5): RPDO1 = torque, a dummy byte (0x0005, UNSIGNED8), controlword; TPDO1 = 0x6077
// (16 bits, not ours: skipped), statusword, position (velocity not needed: derived from
// position); TPDO2 empty. Then the fixed-mapping personality's TPDO1: velocity, position.
TEST(PdoPlan, AnotherOrderAnExtraEntryAndAnotherCobIdAreFollowedByBitOffset) {
  PdoPlan p{};
  const std::uint32_t rpdo[] = {map_entry(0x6071, 0, 16), map_entry(0x0005, 0, 8), map_entry(0x6040, 0, 16)};
  const std::uint32_t tpdo1[] = {map_entry(0x6077, 0, 16), map_entry(0x6041, 0, 16), map_entry(0x6064, 0, 32)};
  ASSERT_TRUE(layout_from_entries(rpdo, 3, 0x305, 1, true, p.rpdo));
  ASSERT_TRUE(layout_from_entries(tpdo1, 3, 0x1A5, 1, true, p.tpdo[0]));
  ASSERT_TRUE(layout_from_entries(nullptr, 0, 0x285, 255, true, p.tpdo[1]));
  EXPECT_EQ(plan_locate(p, true).problem, PlanProblem::kMissing);  // 0x606C needed, absent
  const PlanCheck c = plan_locate(p, false);
  ASSERT_EQ(c.problem, PlanProblem::kOk);
  EXPECT_EQ(p.rpdo.bytes, 5);
  EXPECT_EQ(p.controlword.bit, 24);
  EXPECT_TRUE(p.statusword_every_sync);  // in TPDO1, synchronous
  const hal::CanFrame r = encode_rpdo(p, 0x000F, -2);
  EXPECT_EQ(r.id, 0x305u);
  ASSERT_EQ(r.len, 5);
  const std::uint8_t want[5] = {0xFE, 0xFF, 0x00, 0x0F, 0x00};
  for (int i = 0; i < 5; ++i) EXPECT_EQ(r.data[static_cast<std::size_t>(i)], want[i]) << i;
  // 0x6077 = 0xAAAA skipped, statusword 0x0627, position -5.
  const hal::CanFrame t = frame_of(0x1A5, {0xAA, 0xAA, 0x27, 0x06, 0xFB, 0xFF, 0xFF, 0xFF});
  EXPECT_EQ(tpdo_of(p, frame_of(0x185, {0, 0, 0, 0, 0, 0, 0, 0})), -1);  // the default id is not it
  ASSERT_EQ(tpdo_of(p, t), 0);
  TpdoValues v{};
  ASSERT_EQ(decode_tpdo(p, 0, t, v), Parse::kOk);
  EXPECT_TRUE(v.has_feedback && v.has_statusword && !v.has_velocity);
  EXPECT_EQ(v.position, -5);
  EXPECT_EQ(v.statusword, 0x0627);
  EXPECT_EQ(decode_tpdo(p, 0, frame_of(0x1A5, {0, 0, 0, 0, 0, 0}), v), Parse::kWrongLength);
  // Velocity first, position second (the fixed-mapping personality's TPDO1).
  const std::uint32_t vp[] = {map_entry(0x606C, 0, 32), map_entry(0x6064, 0, 32)};
  const std::uint32_t sw[] = {map_entry(0x6041, 0, 16)};
  ASSERT_TRUE(layout_from_entries(vp, 2, 0x185, 1, true, p.tpdo[0]));
  ASSERT_TRUE(layout_from_entries(sw, 1, 0x285, 255, true, p.tpdo[1]));
  ASSERT_EQ(plan_locate(p, true).problem, PlanProblem::kOk);
  ASSERT_EQ(decode_tpdo(p, 0, frame_of(0x185, {0x07, 0, 0, 0, 0x09, 0, 0, 0}), v), Parse::kOk);
  EXPECT_EQ(v.velocity, 7);
  EXPECT_EQ(v.position, 9);
}

TEST(PdoPlan, AnRpdoObjectTheMasterDoesNotWriteOrAWrongSizeIsRefused) {
  PdoPlan p = default_plan(1, false);
  const std::uint32_t rpdo[] = {map_entry(0x6040, 0, 16), map_entry(0x6071, 0, 16), map_entry(0x60FE, 1, 32)};
  ASSERT_TRUE(layout_from_entries(rpdo, 3, 0x201, 1, true, p.rpdo));
  PlanCheck c = plan_locate(p, true);
  EXPECT_EQ(c.problem, PlanProblem::kForeignRpdoEntry);  // digital outputs (the brake!) as 0
  EXPECT_EQ(c.index, 0x60FE);
  const std::uint32_t tpdo1[] = {map_entry(0x6064, 0, 16), map_entry(0x606C, 0, 32)};
  p = default_plan(1, false);
  ASSERT_TRUE(layout_from_entries(tpdo1, 2, 0x181, 1, true, p.tpdo[0]));
  c = plan_locate(p, true);
  EXPECT_EQ(c.problem, PlanProblem::kWrongSize);
  EXPECT_EQ(c.index, 0x6064);
  const std::uint32_t too_long[] = {map_entry(0x6064, 0, 32), map_entry(0x606C, 0, 32), map_entry(0x6041, 0, 16)};
  EXPECT_FALSE(layout_from_entries(too_long, 3, 0x181, 1, true, p.tpdo[0]));
}

// Through the master: the fixed-mapping drive's layout is read and the RPDO follows it.
TEST(Cia402Interop, FixedMappingIsReadAndFollowed) {
  Rig r;
  r.vcfg.drive[1].personality = sim::Personality::kFixedMapping;
  r.rebuild();
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(bring_up(hal), Code::kOk) << text(hal.fault());
  const std::vector<std::string> n = notes(hal);
  EXPECT_TRUE(has(n, "drive 2 (node 2): 0x1600 (RPDO1 mapping) is read-only: the drive's 2 entries are followed"));
  EXPECT_TRUE(has(n, "drive 2 (node 2): 0x1A00 (TPDO1 mapping) is read-only: the drive's 2 entries are followed"));
  EXPECT_EQ(hal.pdo_plan(1).target_torque.bit, 0);
  EXPECT_EQ(hal.pdo_plan(1).controlword.bit, 16);
  EXPECT_EQ(hal.pdo_plan(1).position.bit, 32);
  EXPECT_EQ(hal.pdo_plan(0).position.bit, 0);
  JointVector q0 = JointVector::Zero(2), qd0 = JointVector::Zero(2);
  ASSERT_EQ(hal.prepare_iteration(q0, qd0), Code::kOk) << text(hal.fault());
  hal::JointState s;
  JointVector t(2);
  t << 2.0, -2.0;  // 10 and -10 per mille
  ASSERT_EQ(hal.read_state(0, s), Code::kOk) << text(hal.fault());
  r.bus->log.clear();
  ASSERT_EQ(hal.write_torque(0, t), Code::kOk) << text(hal.fault());
  for (const auto& f : r.bus->log) {
    if (f.id == 0x202) {  // torque first, then the controlword
      EXPECT_EQ(f.data[0], 0xF6);
      EXPECT_EQ(f.data[1], 0xFF);
      EXPECT_EQ(f.data[2], 0x0F);
    }
  }
  ASSERT_EQ(hal.read_state(1, s), Code::kOk) << text(hal.fault());
  EXPECT_EQ(r.vd->counters().rpdo_length_errors, 0u);
}

TEST(Cia402Interop, EventDrivenStatuswordRefusedGoesEverySyncWithANote) {
  Rig r;
  r.vcfg.drive[0].personality = sim::Personality::kCyclicStatusOnly;
  r.rebuild();
  r.cfg.statusword_cyclic = false;
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(bring_up(hal), Code::kOk) << text(hal.fault());
  EXPECT_TRUE(has(notes(hal), "drive 1 (node 1): 0x1801:02 (TPDO2 transmission type) refuses 255, "
                              "event-driven (0x06090030): the statusword goes every SYNC (type 1), "
                              "+75 bits per cycle on the bus"))
      << ::testing::PrintToString(notes(hal));
  EXPECT_TRUE(hal.pdo_plan(0).statusword_every_sync);
  EXPECT_FALSE(hal.pdo_plan(1).statusword_every_sync);
  EXPECT_EQ(hal.bus_load().bits_per_cycle, 55 + 2 * (95 + 135) + 75);
  JointVector q0 = JointVector::Zero(2), qd0 = JointVector::Zero(2);
  ASSERT_EQ(hal.prepare_iteration(q0, qd0), Code::kOk) << text(hal.fault());
  hal::JointState s;
  const std::uint64_t before = hal.counters().statuswords_received;
  for (Tick k = 0; k < 20; ++k) {
    ASSERT_EQ(hal.read_state(k, s), Code::kOk) << text(hal.fault());
    ASSERT_EQ(hal.write_torque(k, JointVector::Zero(2)), Code::kOk) << text(hal.fault());
  }
  EXPECT_GE(hal.counters().statuswords_received - before, 19u);  // drive 1's, every SYNC
  // A statusword every SYNC still supervises: the drive faulting stops the run.
  EXPECT_EQ(hal.request_safe_stop({}), Code::kOk) << text(hal.fault());
}

TEST(Cia402Interop, AVelocityUnitTheMasterCannotDecodeIsRefusedNamingTheCode) {
  Rig r;
  Loopback* bus = r.bus.get();
  // Node 1 answers 0x60A9 = 0x00B34700 (0xB3: not a unit the master knows).
  r.bus->drop_to_drives = [bus](const hal::CanFrame& f) {
    if (f.id != 0x601 || f.len != 8 || sdo_index(f) != 0x60A9) return false;
    bus->pending().push_back(frame_of(0x581, {0x43, 0xA9, 0x60, 0x00, 0x00, 0x47, 0xB3, 0x00}));
    return true;
  };
  Cia402Hal hal(*r.bus, r.cfg);
  EXPECT_EQ(bring_up(hal), Code::kHalDeviceFault);
  EXPECT_EQ(hal.fault().error, Error::kVelocityUnit);
  EXPECT_EQ(text(hal.fault()),
            "drive 1 (node 1, joint 1): 0x60A9 (SI unit velocity) = 0x00B34700: a velocity unit "
            "the master does not decode, so 0x606C cannot be scaled (velocity_from_position: "
            "true derives it from position)");
  expect_nothing_at_an_unconfirmed_scale(r);
  // With velocity_from_position the unit does not matter: a note, and bring-up goes on.
  Rig r2;
  Loopback* bus2 = r2.bus.get();
  r2.bus->drop_to_drives = [bus2](const hal::CanFrame& f) {
    if (f.id != 0x601 || f.len != 8 || sdo_index(f) != 0x60A9) return false;
    bus2->pending().push_back(frame_of(0x581, {0x43, 0xA9, 0x60, 0x00, 0x00, 0x47, 0xB3, 0x00}));
    return true;
  };
  r2.cfg.drive[0].velocity_from_position = true;
  Cia402Hal hal2(*r2.bus, r2.cfg);
  ASSERT_EQ(bring_up(hal2), Code::kOk) << text(hal2.fault());
  EXPECT_TRUE(has(notes(hal2), "drive 1 (node 1): 0x60A9 (SI unit velocity) = 0x00B34700 not decoded: "
                               "unused, the velocity comes from position (velocity_from_position)"));
}

TEST(Cia402Interop, RpmVelocityUnitIsCheckedOrTakenFromTheDrive) {
  EXPECT_DOUBLE_EQ(si_velocity_units_per_rev_s(0x00B44700u, 4096.0), 60.0);  // rpm
  EXPECT_DOUBLE_EQ(si_velocity_units_per_rev_s(0x00B50300u, 4096.0), 4096.0);  // increments/s
  EXPECT_DOUBLE_EQ(si_velocity_units_per_rev_s(0xFFB44700u, 4096.0), 600.0);  // 0.1 rpm
  EXPECT_DOUBLE_EQ(si_velocity_units_per_rev_s(0x00B40300u, 4096.0), 1.0);  // rev/s
  EXPECT_EQ(si_velocity_units_per_rev_s(0x00B44800u, 4096.0), 0.0);  // 0x48: hour, not decoded
  Rig r;
  r.vcfg.drive[0].personality = sim::Personality::kRpmVelocity;
  r.rebuild();
  r.cfg.drive[0].scale_from_drive = true;
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(bring_up(hal), Code::kOk) << text(hal.fault());
  EXPECT_TRUE(has(notes(hal), "drive 1 (node 1): scale from the drive: 0x60A9 60 velocity units per "
                              "motor rev/s (configuration said 1048576)"))
      << ::testing::PrintToString(notes(hal));
  EXPECT_EQ(hal.config().drive[0].scale.velocity_units_per_rev_s, 60.0);
}

}  // namespace
}  // namespace aslpd::cia402
