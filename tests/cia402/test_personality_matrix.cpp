// The personality matrix (issue 14), in memory: the real-arm example
// (examples/paper-serial-cia402-real-arm.yaml: brakes under the master, preload, return move
// between iterations, no simulation reset) run by the CiA 402 master against two virtual
// drives of each personality (sim/virtual_drives: each a documented behaviour of real drives
// the master was not written against). Each row either
//  - completes, with every iteration's cells equal to those over standard drives within
//    2 LSB of the drive's scale (a personality changes the protocol, not the arm), or
//  - refuses before enable with one line naming the drive, the object and the reason, and
//    then not one RPDO and no torque write (0x6071) has been sent: nothing at a scale, PDO
//    layout or unit that was not confirmed.
// The standard row itself is compared with the in-process twin (same delay, same
// resolutions): on this path (preload, brakes, no simulation reset) it is not equal to the
// last bit (as the paper example with simulation resets is, test_cia402_master): measured
// 36 LSB = 0.06 % at worst, asserted within 0.1 %, not the 2 LSB. The cause, traced per
// tick: the drives' sample at k = 0 equals the twin's sample at k = 1 bit for bit (q and q-dot,
// both joints): the virtual drives step the arm one period under the holding torque at the
// priming SYNC of prepare_iteration, before the first sample, and the twin does not (iteration
// 0 already differs by 22 LSB in max|e2'|). To be closed with the master's continuous SYNC
// grid (issue 20), then tightened to 2 LSB.
// What each row could catch on hardware: the drive that behaves so (docs/cia402.md,
// "Virtual drive personalities"). The same rows over vcan: tests/hil/test_hil_personalities.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "aslpd/config/config.hpp"
#include "config_backend.hpp"
#include "rig.hpp"

namespace aslpd {
namespace {

using sim::Personality;
using testing::text;

struct Row {
  Personality personality;
  bool completes;
  // Refusal rows: what the one line must name besides the drive ("drive 1 (node 1)").
  std::vector<std::string> names;
  // > 0: backend.bus.max_load for this row instead of the example's 0.6.
  double max_bus_load = 0.0;
  // The brake left to the drive (brake control: false) instead of the example's master
  // brake: for personalities whose RPDO1 is fixed or whose frames the bus-load rows count,
  // since a master brake adds 0x60FE:01 to RPDO1 (refused on a fixed RPDO1 without it, test
  // below; +40 bits per drive and cycle).
  bool drive_brake = false;
  // backend.clear_faults: true (a drive found in Fault at bring-up is reset, a note).
  bool clear_faults = false;
};

// The real-arm example's drives and task, two iterations.
tools::SerialStudyConfig real_arm_study() {
  const config::LoadResult res =
      config::load_config(std::string(ASLPD_SOURCE_DIR) + "/examples/paper-serial-cia402-real-arm.yaml");
  EXPECT_TRUE(res.ok());
  const tools::BackendSpec spec = cli::backend_spec(res.config);
  tools::SerialStudyConfig c{};
  c.rate_hz = res.config.task.rate_hz;
  c.iterations = 2;
  c.trace_iterations.clear();
  c.run_up_s = res.config.task.run_up_s;
  c.run_out_s = res.config.task.run_out_s;
  c.return_move = true;
  c.backend = tools::Backend::kCia402;
  c.cia402 = spec.cia402;
  return c;
}

double cell(const IterationReport& r, int i) {
  return i < 2 ? r.metrics.max_abs_e_rad[i] : r.metrics.max_abs_edot_rad_s[i - 2];
}

// Frames the master sent that carry a torque: any RPDO1 (0x200 + node) and any SDO download
// to 0x6071 (target torque: the preload).
int torque_frames(const std::vector<hal::CanFrame>& log) {
  int n = 0;
  for (const auto& f : log) {
    if (f.id >= 0x201 && f.id <= 0x27F) ++n;
    const bool download = f.id >= 0x601 && f.id <= 0x67F && f.len == 8 && (f.data[0] & 0xE0) == 0x20;
    if (download && f.data[1] == 0x71 && f.data[2] == 0x60) ++n;
  }
  return n;
}

class Matrix : public ::testing::TestWithParam<Row> {};

TEST_P(Matrix, CompletesEqualToTheTwinOrRefusesBeforeEnableNamingTheObject) {
  const Row& row = GetParam();
  testing::Cia402Rig r;
  for (int i = 0; i < 2; ++i) r.vcfg.drive[i].personality = row.personality;
  r.vd = std::make_unique<sim::VirtualDrives>(r.vcfg);
  r.bus = std::make_unique<testing::Loopback>(*r.vd);
  tools::SerialStudyConfig c = real_arm_study();
  c.cia402_bus = r.bus.get();
  if (row.max_bus_load > 0.0) c.cia402.max_bus_load = row.max_bus_load;
  if (row.drive_brake) {
    for (int i = 0; i < 2; ++i) c.cia402.drive[i].brake_control = false;
  }
  c.cia402.clear_faults = row.clear_faults;
  const cia402::Cia402Config drives = c.cia402;
  tools::SerialStudy over;
  const std::string err = over.configure(c);
  if (!row.completes) {
    ASSERT_NE(err, "") << "bring-up went through against " << sim::to_string(row.personality);
    std::string line = err;
    while (!line.empty() && line.back() == '\n') line.pop_back();
    EXPECT_EQ(line.find('\n'), std::string::npos) << "more than one line: " << err;
    EXPECT_NE(err.find("drive 1 (node 1"), std::string::npos) << err;
    for (const std::string& name : row.names) EXPECT_NE(err.find(name), std::string::npos) << err;
    EXPECT_EQ(torque_frames(r.bus->log), 0) << err;
    for (int i = 0; i < 2; ++i) EXPECT_EQ(r.vd->enables(i), 0u) << err;
    std::printf("%-20s refused: %s\n", sim::to_string(row.personality), err.c_str());
    return;
  }
  ASSERT_EQ(err, "") << sim::to_string(row.personality);
  std::vector<IterationReport> a;
  for (int j = 0; j < c.iterations; ++j) a.push_back(over.run_iteration(j));

  // The reference: the same run over standard drives, or for the standard row the twin.
  std::vector<IterationReport> ref;
  const bool standard = row.personality == Personality::kStandard;
  if (standard) {
    tools::SerialStudyConfig t = c;
    t.backend = tools::Backend::kInProcess;
    t.cia402_bus = nullptr;
    t.actuation_delay_ticks = 1;
    t.sensor = tools::cia402_equivalent_sensor(drives);
    tools::SerialStudy twin;
    ASSERT_EQ(twin.configure(t), "");
    for (int j = 0; j < c.iterations; ++j) ref.push_back(twin.run_iteration(j));
  } else {
    testing::Cia402Rig s;
    tools::SerialStudyConfig t = c;
    t.cia402_bus = s.bus.get();
    tools::SerialStudy std_run;
    ASSERT_EQ(std_run.configure(t), "");
    for (int j = 0; j < c.iterations; ++j) ref.push_back(std_run.run_iteration(j));
  }
  double worst_lsb = 0.0, worst_rel = 0.0;
  for (int j = 0; j < c.iterations; ++j) {
    const IterationReport& x = a[static_cast<std::size_t>(j)];
    const IterationReport& y = ref[static_cast<std::size_t>(j)];
    ASSERT_EQ(x.result, Code::kOk) << "iteration " << j << ": " << text(over.cia402_hal()->fault());
    ASSERT_EQ(y.result, Code::kOk) << "reference iteration " << j;
    for (int i = 0; i < 4; ++i) {
      const double lsb = i < 2 ? drives.drive[i].scale.position_lsb_rad()
                               : drives.drive[i - 2].scale.velocity_lsb_rad_s();
      const double d = std::fabs(cell(x, i) - cell(y, i));
      if (standard) {
        EXPECT_LE(d, 1e-3 * std::fabs(cell(y, i))) << "iteration " << j << " cell " << i;
      } else {
        EXPECT_LE(d, 2.0 * lsb) << "iteration " << j << " cell " << i;
      }
      worst_lsb = std::fmax(worst_lsb, d / lsb);
      worst_rel = std::fmax(worst_rel, d / std::fabs(cell(y, i)));
    }
  }
  std::printf("%-20s completed %d iterations: worst cell %.2f LSB (%.4f %%) from %s\n",
              sim::to_string(row.personality), c.iterations, worst_lsb, 100.0 * worst_rel,
              standard ? "the in-process twin" : "the run over standard drives");
}

// A personality run with a configuration change against the run over standard drives with
// the same change (scale_from_drive aside: standard drives hold the configuration's scale).
// Iteration 0 starts at rest on both, so every cell must agree within 2 LSB. A later
// iteration starts where a return move ended, and with velocity_from_position the first
// velocity sample of each run is still the drive's own 0x606C (test_cia402_master,
// VelocityFromPositionDifferences): 1 rpm there, absent (0) on fixed-mapping-short, one
// increment/s on a standard drive. That one sample differs, the return move ends in a
// slightly different state, and the cells of later iterations agree only within
// `later_rel` of their value (measured below, printed).
void expect_completes_like_standard(Personality personality, bool scale_from_drive, double later_rel,
                                    bool drive_brake = false) {
  testing::Cia402Rig r;
  for (int i = 0; i < 2; ++i) r.vcfg.drive[i].personality = personality;
  r.rebuild();
  tools::SerialStudyConfig c = real_arm_study();
  const cia402::Cia402Config drives = c.cia402;
  for (int i = 0; i < 2; ++i) {
    c.cia402.drive[i].scale_from_drive = scale_from_drive;
    c.cia402.drive[i].velocity_from_position = true;
    c.cia402.drive[i].brake_control = !drive_brake;
  }
  c.cia402_bus = r.bus.get();
  tools::SerialStudy over;
  ASSERT_EQ(over.configure(c), "") << sim::to_string(personality);
  testing::Cia402Rig s;
  tools::SerialStudyConfig t = real_arm_study();
  for (int i = 0; i < 2; ++i) {
    t.cia402.drive[i].velocity_from_position = true;
    t.cia402.drive[i].brake_control = !drive_brake;
  }
  t.cia402_bus = s.bus.get();
  tools::SerialStudy std_run;
  ASSERT_EQ(std_run.configure(t), "");
  double worst_lsb0 = 0.0, worst_rel = 0.0;
  for (int j = 0; j < c.iterations; ++j) {
    const IterationReport x = over.run_iteration(j);
    const IterationReport y = std_run.run_iteration(j);
    ASSERT_EQ(x.result, Code::kOk) << "iteration " << j << ": " << text(over.cia402_hal()->fault());
    ASSERT_EQ(y.result, Code::kOk) << "reference iteration " << j;
    for (int i = 0; i < 4; ++i) {
      const double lsb = i < 2 ? drives.drive[i].scale.position_lsb_rad()
                               : drives.drive[i - 2].scale.velocity_lsb_rad_s();
      const double d = std::fabs(cell(x, i) - cell(y, i));
      if (j == 0) {
        EXPECT_LE(d, 2.0 * lsb) << "iteration 0 cell " << i;
        worst_lsb0 = std::fmax(worst_lsb0, d / lsb);
      } else {
        EXPECT_LE(d, later_rel * std::fabs(cell(y, i))) << "iteration " << j << " cell " << i;
        worst_rel = std::fmax(worst_rel, d / std::fabs(cell(y, i)));
      }
    }
  }
  std::printf("%-20s completed (scale_from_drive %d, velocity_from_position 1): iteration 0 "
              "worst cell %.2f LSB, later iterations %.4f %% from standard drives\n",
              sim::to_string(personality), scale_from_drive, worst_lsb0, 100.0 * worst_rel);
}

// cyclic-status-only at the example's max_load 0.6: the statusword every SYNC costs two
// more frames per cycle; the second drive's plan takes the bus to 66.7 %: refused naming it,
// before any drive is enabled.
TEST(MatrixWithConfiguration, CyclicStatusOnlyAboveTheBusLoadIsRefusedNamingTheDrive) {
  testing::Cia402Rig r;
  for (int i = 0; i < 2; ++i) r.vcfg.drive[i].personality = Personality::kCyclicStatusOnly;
  r.rebuild();
  tools::SerialStudyConfig c = real_arm_study();
  c.cia402_bus = r.bus.get();
  for (int i = 0; i < 2; ++i) c.cia402.drive[i].brake_control = false;  // RPDO1 as before
  tools::SerialStudy over;
  const std::string err = over.configure(c);
  EXPECT_NE(err.find("drive 2 (node 2, joint 2): with this drive's PDO layout the cyclic frames "
                     "need 66.7 % of the bus (665 bits per cycle), above max_bus_load 60.0 %"),
            std::string::npos)
      << err;
  EXPECT_EQ(torque_frames(r.bus->log), 0) << err;
  for (int i = 0; i < 2; ++i) EXPECT_EQ(r.vd->enables(i), 0u) << err;
}

// rpm-velocity with the drive's scale: 0x60A9 says rpm, so 0x606C is read at 60 units per
// motor rev/s, a resolution of 1 rpm (0.105 rad/s). With scale_from_drive alone the run does
// not complete: the return move's D term (80 N m s/rad) on 1-rpm steps chatters by 8 N m
// and never settles within 1e-2 rad/s (kReturnTimeout, seen). Hence velocity_from_position as
// well, which docs/cia402.md advises for an rpm drive; the velocity cells are then compared
// too, since the velocity comes from positions (2^20 increments per rev) on both sides.
TEST(MatrixWithConfiguration, RpmVelocityWithScaleFromDriveCompletes) {
  expect_completes_like_standard(Personality::kRpmVelocity, true, 5e-3);
}

// fixed-mapping-short with velocity_from_position: 0x606C is not needed (in no PDO: the
// first sample's velocity is 0), the velocity comes from position differences.
TEST(MatrixWithConfiguration, FixedMappingShortWithVelocityFromPositionCompletes) {
  expect_completes_like_standard(Personality::kFixedMappingShort, false, 5e-3, true);
}

// fixed-mapping with the example's master brake: its fixed RPDO1 (0x6071, 0x6040) cannot carry
// the brake bit 0x60FE:01, which must travel with the stop frame: refused naming it, before
// any drive is enabled (issue 14; before, the brake went by SDO ahead of the stop frames).
TEST(MatrixWithConfiguration, FixedMappingWithTheMastersBrakeIsRefusedNamingTheBrakeEntry) {
  testing::Cia402Rig r;
  for (int i = 0; i < 2; ++i) r.vcfg.drive[i].personality = Personality::kFixedMapping;
  r.rebuild();
  tools::SerialStudyConfig c = real_arm_study();
  c.cia402_bus = r.bus.get();
  tools::SerialStudy over;
  const std::string err = over.configure(c);
  EXPECT_NE(err.find("drive 1 (node 1, joint 1): brake_control: RPDO1 cannot carry 0x60FE:01 "
                     "(digital outputs) as its third entry (fixed mapping without it)"),
            std::string::npos)
      << err;
  EXPECT_EQ(torque_frames(r.bus->log), 0) << err;
  for (int i = 0; i < 2; ++i) EXPECT_EQ(r.vd->enables(i), 0u) << err;
}

// torque-ignored: brought up (nothing at bring-up says it ignores 0x6071), then stopped by
// the bit-12 fault within follows_command_syncs SYNCs of the first iteration's start (here
// the return move's), through the safe stop; nothing is learned (the store stays zero) and
// no further iteration runs.
TEST(MatrixWithConfiguration, TorqueIgnoredIsStoppedWithTheBit12FaultAndNoLearningPastIt) {
  testing::Cia402Rig r;
  for (int i = 0; i < 2; ++i) r.vcfg.drive[i].personality = Personality::kTorqueIgnored;
  r.rebuild();
  tools::SerialStudyConfig c = real_arm_study();
  c.cia402_bus = r.bus.get();
  tools::SerialStudy over;
  ASSERT_EQ(over.configure(c), "");
  const IterationReport x = over.run_iteration(0);
  ASSERT_NE(x.result, Code::kOk);
  const cia402::Cia402Hal& hal = *over.cia402_hal();
  EXPECT_EQ(hal.fault().error, cia402::Error::kTorqueIgnored) << text(hal.fault());
  EXPECT_LE(hal.fault().tick, c.cia402.follows_command_syncs);
  EXPECT_NE(text(hal.fault()).find("drive 1 ignores the target torque (statusword bit 12 = 0"),
            std::string::npos)
      << text(hal.fault());
  EXPECT_TRUE(hal.safe_stopped());
  JointVector ff(2);
  for (Tick k : {0, 1, 100, 1000}) {
    over.controller().store().read(k, ff);
    EXPECT_EQ(ff(0), 0.0) << k;
    EXPECT_EQ(ff(1), 0.0) << k;
  }
  std::printf("%-20s stopped: %s\n", "torque-ignored", text(hal.fault()).c_str());
}

// current-limit: the drives clip at 30 % of 0x6076 and say so with statusword bit
// 11; the iterations complete, and the clipped ticks are counted per drive and iteration
// (what `aslpd run` prints after the iteration's row; none over standard drives).
TEST(MatrixWithConfiguration, CurrentLimitCompletesWithBit11CountsReported) {
  testing::Cia402Rig r;
  // At the example's 200 N m rated torque the limit is 60 N m, less than the task needs: the
  // arm misses its error bound in iteration 0 (kErrorBound, seen). A 300 N m drive (limit
  // 90 N m) clips in iteration 1 and completes (measured: 633 ticks of drive 1; 340 N m:
  // 301 ticks; 360 N m and more: no clipping in two iterations).
  const double rated_mNm = 300000.0;
  for (int i = 0; i < 2; ++i) {
    r.vcfg.drive[i].personality = Personality::kCurrentLimit;
    r.vcfg.drive[i].rated_torque_mNm = static_cast<std::uint32_t>(rated_mNm);
  }
  r.rebuild();
  tools::SerialStudyConfig c = real_arm_study();
  for (int i = 0; i < 2; ++i) c.cia402.drive[i].scale.rated_torque_mNm = rated_mNm;
  c.cia402_bus = r.bus.get();
  tools::SerialStudy over;
  ASSERT_EQ(over.configure(c), "");
  std::int64_t clipped = 0;
  for (int j = 0; j < c.iterations; ++j) {
    const IterationReport x = over.run_iteration(j);
    ASSERT_EQ(x.result, Code::kOk) << "iteration " << j << ": " << text(over.cia402_hal()->fault());
    for (int d = 0; d < 2; ++d) {
      std::printf("current-limit        iteration %d drive %d: bit 11 in %lld ticks\n", j, d + 1,
                  static_cast<long long>(over.cia402_hal()->limit_ticks(d)));
      clipped += over.cia402_hal()->limit_ticks(d);
    }
  }
  EXPECT_GT(clipped, 0);
  testing::Cia402Rig s;
  tools::SerialStudyConfig t = real_arm_study();
  t.cia402_bus = s.bus.get();
  tools::SerialStudy std_run;
  ASSERT_EQ(std_run.configure(t), "");
  for (int j = 0; j < t.iterations; ++j) {
    ASSERT_EQ(std_run.run_iteration(j).result, Code::kOk);
    for (int d = 0; d < 2; ++d) EXPECT_EQ(std_run.cia402_hal()->limit_ticks(d), 0) << j << " " << d;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Personalities, Matrix,
    ::testing::Values(Row{Personality::kStandard, true, {}},
                      Row{Personality::kMinimalPdos, true, {}},
                      Row{Personality::kRoInterpolation, true, {}},
                      Row{Personality::kNoSpeedLimit, true, {}},
                      Row{Personality::kSlowBoot, true, {}},
                      Row{Personality::kSlowSdo, true, {}},
                      Row{Personality::kScaleMismatch, false, {"0x6076", "10000", "200000"}},
                      // The master reads the static mapping (another order) and follows it.
                      Row{Personality::kFixedMapping, true, {}, 0.0, true},
                      Row{Personality::kFixedMappingShort, false,
                          {"0x606C (velocity actual value) is in none of the drive's TPDOs and "
                           "its mapping is fixed"}},
                      // TPDO2 type 255 refused: the statusword goes every SYNC instead,
                      // 75 bits more per drive and cycle: 66.7 % of the bus at 1 kHz for
                      // two drives, above the example's max_load 0.6 (refused, test below),
                      // so this row allows 0.7.
                      Row{Personality::kCyclicStatusOnly, true, {}, 0.7, true},
                      Row{Personality::kRpmVelocity, false,
                          {"0x60A9", "0x00B44700", "drive 60,", "configuration 1048576 ",
                           "scale_from_drive: true)"}},
                      // Issue 14's safety policies. In Fault at power-on (0x603F 0x2310, an
                      // EMCY): refused, not reset silently; with clear_faults reset (a note)
                      // and the run is the standard one.
                      Row{Personality::kFaultedAtBoot, false,
                          {"in fault at bring-up", "0x603F 0x2310", "EMCY 0x2310/",
                           "not reset (clear_faults: true or --clear-faults"}},
                      Row{Personality::kFaultedAtBoot, true, {}, 0.0, false, true},
                      // 0x605A and 0x605E read-only at 0 (coast): refused naming the first.
                      Row{Personality::kFixedReactions, false,
                          {"0x605A is read-only and holds 0: refused", "motor free to rotate",
                           "coast_allowed: true"}}),
    [](const ::testing::TestParamInfo<Row>& i) {
      std::string s = sim::to_string(i.param.personality);
      if (i.param.clear_faults) s += "-clear-faults";
      for (char& ch : s) ch = ch == '-' ? '_' : ch;
      return s;
    });

}  // namespace
}  // namespace aslpd
