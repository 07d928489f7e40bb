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
// resolutions): with return moves between iterations it is not equal to the last bit (as the
// paper example with simulation resets is, test_cia402_master): measured 36 LSB = 0.06 % at
// worst, asserted within 0.1 % (each return move ends once the arm is within its settling
// tolerance, and the two arms reach it in slightly different states).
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
int torque_frames(const std::vector<socketcan::Frame>& log) {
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

INSTANTIATE_TEST_SUITE_P(
    Personalities, Matrix,
    ::testing::Values(Row{Personality::kStandard, true, {}},
                      Row{Personality::kMinimalPdos, true, {}},
                      Row{Personality::kRoInterpolation, true, {}},
                      Row{Personality::kNoSpeedLimit, true, {}},
                      Row{Personality::kSlowBoot, true, {}},
                      Row{Personality::kSlowSdo, true, {}},
                      Row{Personality::kScaleMismatch, false, {"0x6076", "10000", "200000"}}),
    [](const ::testing::TestParamInfo<Row>& i) {
      std::string s = sim::to_string(i.param.personality);
      for (char& ch : s) ch = ch == '-' ? '_' : ch;
      return s;
    });

}  // namespace
}  // namespace aslpd
