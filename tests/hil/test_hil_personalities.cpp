// HIL over a real vcan0 (natively or in the throwaway VM, via tools/vm/with-vcan.sh): the main
// rows of the personality matrix (issue 14; all rows in memory: tests/cia402/
// test_personality_matrix.cpp). `aslpd run` on the real-arm example (one iteration: return
// move, run-up, task, run-out) against `aslpd plant --protocol cia402 --personality NAME`,
// two processes on a real bus with its frame times and scheduling:
//  - completing rows: iterations.csv byte for byte equal to the same run over standard
//    drives (a personality changes the protocol, not the arm; the lockstep makes the run
//    deterministic). Catches a master whose adaptation works in memory but not on a bus:
//    a PDO it did not reconfigure still sending, a frame length it decodes wrongly;
//  - refusing rows: exit 2 before enable, the one line naming drive, object and
//    values, and on the wire (a monitor socket, decoded by hand) not one RPDO and no SDO
//    write to 0x6071: a drive of another scale never sees a torque.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "aslpd/socketcan/socket.hpp"
#include "hil_support.hpp"

namespace aslpd {
namespace {

namespace fs = std::filesystem;
using hil::iface;
using hil::Monitor;
using hil::Plant;
using hil::slurp;
using hil::spawn;
using hil::wait_exit;
using hil::write_real_arm_example;

struct Outcome {
  int code;
  std::string out;
  std::string err;
};

Outcome run_example(const fs::path& d, const std::string& name) {
  const std::string out = (d / (name + ".stdout")).string();
  const std::string err = (d / (name + ".stderr")).string();
  const pid_t pid = spawn({ASLPD_CLI, "run", (d / "real-arm.yaml").string(), "--out", (d / name).string()},
                          out, err);
  if (pid <= 0) return {-1, "", "spawn failed"};
  const int code = wait_exit(pid);
  return {code, slurp(out), slurp(err)};
}

// The example as written, on the runner's interface, one iteration.
fs::path scratch() {
  const fs::path d = "/tmp/aslpd_hil_personalities";
  static bool made = false;
  if (!made) {
    fs::remove_all(d);
    fs::create_directories(d);
    EXPECT_EQ(write_real_arm_example((d / "real-arm.yaml").string(), 1), "")
        << "line not in the example";
    made = true;
  }
  return d;
}

// Frames that carry a torque: RPDO1 (0x200 + node) and expedited SDO downloads to 0x6071.
int torque_frames(const std::vector<Monitor::Rec>& recs) {
  int n = 0;
  for (const auto& r : recs) {
    const hal::CanFrame& f = r.f;
    if (f.id >= 0x201 && f.id <= 0x27F) ++n;
    if (f.id >= 0x601 && f.id <= 0x67F && f.len == 8 && (f.data[0] & 0xE0) == 0x20 &&
        f.data[1] == 0x71 && f.data[2] == 0x60) {
      ++n;
    }
  }
  return n;
}

Outcome run_against(const char* personality, const std::string& name, std::vector<Monitor::Rec>* recs) {
  const fs::path d = scratch();
  Monitor mon;
  EXPECT_TRUE(mon.ok()) << "no " << iface();
  Plant plant({"--protocol", "cia402", "--nodes", "1,2", "--personality", personality});
  EXPECT_GT(plant.pid(), 0);
  EXPECT_TRUE(plant.ready()) << slurp(plant.log());
  Outcome o = run_example(d, name);
  EXPECT_TRUE(mon.drain()) << "the monitor did not catch up with the bus";
  if (recs != nullptr) *recs = mon.snapshot();
  return o;
}

const std::string& standard_csv() {
  static const std::string csv = [] {
    const Outcome o = run_against("standard", "standard", nullptr);
    EXPECT_EQ(o.code, 0) << o.err;
    return slurp(scratch() / "standard" / "iterations.csv");
  }();
  return csv;
}

class Completes : public ::testing::TestWithParam<const char*> {};

TEST_P(Completes, IterationsCsvEqualsTheRunOverStandardDrives) {
  const std::string& ref = standard_csv();
  ASSERT_EQ(std::count(ref.begin(), ref.end(), '\n'), 1 + 1 * 2) << ref;  // header + 1 x 2 joints
  std::string name = GetParam();
  const Outcome o = run_against(GetParam(), name, nullptr);
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_EQ(slurp(scratch() / name / "iterations.csv"), ref);
  std::printf("%s: %s", GetParam(), o.err.c_str());
}

INSTANTIATE_TEST_SUITE_P(Personalities, Completes,
                         // fixed-mapping: a Refusal below with the example's master brakes
                         // (issue 14); it completes with the drive's own brake in memory
                         // (test_personality_matrix).
                         ::testing::Values("minimal-pdos", "ro-interpolation", "no-speed-limit"),
                         [](const ::testing::TestParamInfo<const char*>& i) {
                           std::string s = i.param;
                           for (char& c : s) c = c == '-' ? '_' : c;
                           return s;
                         });

struct Refusal {
  const char* personality;
  const char* line;  // what the one line must say after "drive 1 (node 1, joint 1): "
};

class Refuses : public ::testing::TestWithParam<Refusal> {};

TEST_P(Refuses, BeforeEnableWithNoTorqueOnTheBusNamingObjectAndValues) {
  const Refusal& r = GetParam();
  std::vector<Monitor::Rec> recs;
  const Outcome o = run_against(r.personality, r.personality, &recs);
  EXPECT_EQ(o.code, 2) << o.err;  // the configuration does not fit the drive
  EXPECT_NE(o.err.find(std::string("drive 1 (node 1, joint 1): ") + r.line), std::string::npos)
      << o.err;
  EXPECT_GT(recs.size(), 10u);  // the bring-up's SDOs are on the bus: the monitor saw them
  EXPECT_EQ(torque_frames(recs), 0);
  const fs::path csv = scratch() / r.personality / "iterations.csv";
  EXPECT_FALSE(fs::exists(csv) && fs::file_size(csv) > 40) << "an iteration ran";
  std::printf("%s: exit %d: %s", r.personality, o.code, o.err.c_str());
}

INSTANTIATE_TEST_SUITE_P(
    Personalities, Refuses,
    ::testing::Values(
        Refusal{"scale-mismatch", "0x6076 rated torque: drive 10000 mN m, configuration 200000 mN m"},
        Refusal{"fixed-mapping-short", "0x606C (velocity actual value) is in none of the drive's TPDOs"},
        // The master's brake bit must travel in RPDO1 (0x60FE:01), which the fixed RPDO1 lacks.
        Refusal{"fixed-mapping", "brake_control: RPDO1 cannot carry 0x60FE:01 (digital outputs)"},
        Refusal{"rpm-velocity", "0x60A9 SI unit velocity 0x00B44700: drive 60, configuration 1048576"}),
    [](const ::testing::TestParamInfo<Refusal>& i) {
      std::string s = i.param.personality;
      for (char& c : s) c = c == '-' ? '_' : c;
      return s;
    });

}  // namespace
}  // namespace aslpd
