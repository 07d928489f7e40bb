// Holding-brake control through 0x60FE (hal/cia402) against the virtual drives in memory:
// the brake opens only once the drive is in "operation enabled" (with the holding torque
// preloaded) and closes before the power stage goes off, on shutdown and on a safe stop.
// The virtual drives count every moment a node had neither power stage nor brake
// (brake_drops): a real arm would have fallen then.
#include <gtest/gtest.h>

#include <string>

#include "aslpd/cia402/cia402_hal.hpp"
#include "rig.hpp"
#include "serial_arm_gravity.hpp"
#include "serial_study.hpp"

namespace aslpd::cia402 {
namespace {

using testing::text;

// The common rig with brake control (0x60FE) on both drives.
struct Rig : testing::Cia402Rig {
  Rig() {
    for (int d = 0; d < 2; ++d) cfg.drive[d].brake_control = true;
  }
};

// Position in the bus log of the first SDO download to node of index with value, from `from`.
std::size_t find_write(const std::vector<hal::CanFrame>& log, std::uint32_t node, int index,
                       std::uint32_t value, std::size_t from = 0) {
  for (std::size_t i = from; i < log.size(); ++i) {
    const auto& f = log[i];
    if (f.id != 0x600 + node || (f.data[0] & 0xE3) != 0x23) continue;
    const std::uint32_t v = static_cast<std::uint32_t>(f.data[4] | (f.data[5] << 8) |
                                                       (f.data[6] << 16) | (f.data[7] << 24));
    if ((f.data[1] | (f.data[2] << 8)) == index && v == value) return i;
  }
  return log.size();
}

TEST(Cia402Brake, ReleasedOnlyAfterOperationEnabledAppliedBeforeDisable) {
  Rig r;
  const tools::SerialArmGravity gravity;
  Cia402Hal hal(*r.bus, r.cfg);
  hal.set_gravity_model(&gravity);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  ASSERT_EQ(hal.activate(), Code::kOk) << text(hal.fault());
  const auto& log = r.bus->log;
  for (std::uint32_t node = 1; node <= 2; ++node) {
    const int d = static_cast<int>(node) - 1;
    EXPECT_FALSE(r.vd->brake_applied(d));
    EXPECT_EQ(r.vd->brake_drops(d), 0u);
    // On the wire: "set brake" 0x60FE:1 = 1 and the mask 0x60FE:2 = 1 at configuration, the
    // enable-operation controlword, then 0x60FE:1 = 0.
    const std::size_t mask = find_write(log, node, 0x60FE, 1);
    const std::size_t enable = find_write(log, node, 0x6040, 0x000F);
    const std::size_t release = find_write(log, node, 0x60FE, 0, enable);
    ASSERT_LT(mask, enable) << node;
    ASSERT_LT(release, log.size()) << node;
    EXPECT_EQ(log[release].data[3], 1) << node;  // sub-index 1: the outputs
  }
  const std::size_t before = log.size();
  ASSERT_EQ(hal.deactivate(), Code::kOk) << text(hal.fault());
  for (std::uint32_t node = 1; node <= 2; ++node) {
    const int d = static_cast<int>(node) - 1;
    EXPECT_TRUE(r.vd->brake_applied(d));
    EXPECT_EQ(r.vd->brake_drops(d), 0u) << "node " << node << " lost power with its brake open";
    const std::size_t apply = find_write(log, node, 0x60FE, 1, before);
    const std::size_t off = find_write(log, node, 0x6040, 0x0000, before);
    EXPECT_LT(apply, off) << node;
  }
}

TEST(Cia402Brake, SafeStopAppliesTheBrakeBeforeThePowerStageGoesOff) {
  Rig r;
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  ASSERT_EQ(hal.activate(), Code::kOk) << text(hal.fault());
  JointVector q0(2), v0(2), t(2);
  q0 << 0.0, 1.0;
  v0 << 0.0, 0.0;
  ASSERT_EQ(hal.prepare_iteration(q0, v0), Code::kOk);
  hal::JointState s{};
  for (Tick k = 0; k < 10; ++k) {
    ASSERT_EQ(hal.read_state(k, s), Code::kOk);
    t << 100.0, 6.0;
    ASSERT_EQ(hal.write_torque(k, t), Code::kOk);
  }
  ASSERT_EQ(hal.request_safe_stop(FaultDetail{Code::kErrorBound, 10, 0, 0.0}), Code::kOk);
  for (int d = 0; d < 2; ++d) {
    EXPECT_EQ(r.vd->state(d), sim::DriveState::kSwitchOnDisabled);  // 0x605A = 2
    EXPECT_TRUE(r.vd->brake_applied(d));
    EXPECT_EQ(r.vd->brake_drops(d), 0u) << d;
  }
  // The next iteration re-enables and releases again, in that order.
  ASSERT_EQ(hal.prepare_iteration(q0, v0), Code::kOk) << text(hal.fault());
  for (int d = 0; d < 2; ++d) {
    EXPECT_FALSE(r.vd->brake_applied(d));
    EXPECT_EQ(r.vd->brake_drops(d), 0u) << d;
  }
}

TEST(Cia402Brake, WithoutBrakeControlNothingIsWrittenTo0x60FE) {
  Rig r;
  r.cfg.drive[0].brake_control = r.cfg.drive[1].brake_control = false;
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  ASSERT_EQ(hal.activate(), Code::kOk) << text(hal.fault());
  ASSERT_EQ(hal.deactivate(), Code::kOk);
  for (const auto& f : r.bus->log) {
    const bool brake = (f.id == 0x601 || f.id == 0x602) && f.data[1] == 0xFE && f.data[2] == 0x60;
    EXPECT_FALSE(brake);
  }
  r.cfg.drive[0].brake_release_s = -1.0;
  EXPECT_EQ(Cia402Hal(*r.bus, r.cfg).configure(1e-3), Code::kConfigLimitInvalid);
}

}  // namespace
}  // namespace aslpd::cia402
