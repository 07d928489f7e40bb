// HIL over a real vcan0 (natively or in the throwaway VM, via tools/vm/with-vcan.sh), issue
// 20: the real master (`aslpd run` on the real-arm example, watchdogs as on hardware at
// 1 kHz: RPDO event timer, heartbeat consumers <= 100 ms) against virtual drives that live
// in real time (`aslpd plant --protocol cia402 --clock wall`): the arm integrates on the wall
// clock, so a dead or stalled master shows as what a real arm would do. SYNC-locked drives
// (the default, and all of main before issue 20) freeze the arm on any stop: there a dead
// master costs nothing and these scenarios cannot be expressed. Run against `--clock sync`
// (tried): scenario 1 fails (no stop, no fall: the arm froze where it was); scenario 3 passes
// (the watchdogs and the master's stall detection are the same in both modes).
//  1. the master SIGKILLed mid-iteration: the drives stop the arm on their own (watchdog ->
//     0x6007 fault -> 0x605E torque ramp at 0x6087 -> power off -> brake grips after its
//     engage time); the arm's fall is printed and bounded, for a master-owned brake
//     (brake.control: true) and for the drive's own brake logic;
//  3. the master stalled 200 ms (SIGSTOP, SIGCONT): the drives' watchdogs act (their counters
//     show it); resumed, the master sees it and stops (non-zero exit); nothing is learned
//     from that iteration (no profile saved for it, no row for it).
// Both are injected ~0.2 s into iteration 0 (kInjectAtSync).
// Figures (VM timing, falls) go to stdout; the plant prints its counters at exit.
#include <signal.h>

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "hil_support.hpp"

namespace {

namespace fs = std::filesystem;

using aslpd::hil::Monitor;
using aslpd::hil::Plant;
using aslpd::hil::slurp;
using aslpd::hil::spawn;
using aslpd::hil::wait_exit;
using aslpd::hil::write_real_arm_example;

constexpr double kBrakeEngage_s = 0.04;  // = brake.apply_s below

// The watchdog time (drives: RPDO event timer and the master's heartbeat; master: the drives'
// heartbeats; its TPDO wait is 0.9 of it): 0.1 s as on hardware at 1 kHz, or
// $ASLPD_HIL_WATCHDOG_S (0.05..0.19: below the 200 ms stall) on a host too loaded for that.
double watchdog_s() {
  const char* e = std::getenv("ASLPD_HIL_WATCHDOG_S");
  const double w = e != nullptr ? std::atof(e) : 0.1;
  return w >= 0.05 && w <= 0.19 ? w : 0.1;
}
std::string num(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3f", x);
  return b;
}
// Where the fault is injected: this many SYNCs into the run, i.e. ~0.2 s into iteration 0's
// run-up from rest (iteration 0 starts a few SYNCs after bring-up). Not later: in the
// software-emulated VM on a loaded host the master's SYNC comes late now and then (measured:
// gaps of 22-149 ms between SYNCs), the arm honestly moves meanwhile, and the master's
// implausible-feedback check (one period's motion, 0.012 rad) trips before the scenario's own
// fault; the longer the run, the likelier (at 0.5 s in, 2 of 3 attempts did).
constexpr int kInjectAtSync = 200;

// Waits until the bus has carried `n` SYNCs (or the run ended, or 60 s passed).
bool wait_syncs(Monitor& mon, int n, pid_t pid) {
  const double until = aslpd::hil::now_s() + 60.0;
  while (aslpd::hil::now_s() < until) {
    int syncs = 0;
    for (const auto& r : mon.snapshot()) syncs += r.f.id == 0x080;
    if (syncs >= n) return true;
    siginfo_t info{};  // ended (a zombie, left for wait_exit)?
    if (waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOHANG | WNOWAIT) != 0 ||
        info.si_pid != 0) {
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

// The real-arm example, 2 iterations, with hardware watchdogs and a profile file: the
// drives consume the master's heartbeat (0x1016, 20 ms period) at 100 ms and time out RPDOs
// (0x1400:5) at 100 ms; the master consumes the drives' heartbeats (20 ms) at 100 ms and
// waits 90 ms for a TPDO (hardware: ~50; the VM's scheduling gaps reach tens of ms). The
// brake's release and apply times 40 ms (the example's 80 ms release left 20 ms to the RPDO
// timer, less than the VM's gaps: the drives faulted during bring-up). Bus load limit 0.65:
// the 20 ms heartbeats take the example's 59.5 % to 60.5 %.
// brake_control false: the drives' own brake logic. "" when written, else what failed.
std::string write_config(const fs::path& path, const fs::path& profile, bool brake_control) {
  const std::string err = write_real_arm_example(path.string(), 2);
  if (!err.empty()) return err;
  std::string s = slurp(path.string());
  const std::vector<std::pair<std::string, std::string>> reps = {
      {"    master_heartbeat_period_s: 0.1\n", "    master_heartbeat_period_s: 0.02\n"},
      {"    master_heartbeat_timeout_s: 3.0", "    master_heartbeat_timeout_s: " + num(watchdog_s())},
      {"    drive_heartbeat_period_s: 0.1\n", "    drive_heartbeat_period_s: 0.02\n"},
      {"    rpdo_timeout_s: 2.0\n", "    rpdo_timeout_s: " + num(watchdog_s()) + "\n"},
      {"    tpdo_timeout_s: 1.0 ", "    tpdo_timeout_s: " + num(0.9 * watchdog_s()) + " "},
      {"    max_load: 0.6 ", "    max_load: 0.65 "},
      {"# profile:\n#   path: out/paper-serial-cia402-real-arm/serial.profile\n#   ramp_in_s: 0.5",
       "profile:\n  path: " + profile.string() + "\n"}};
  for (const auto& [from, to] : reps) {
    const auto at = s.find(from);
    if (at == std::string::npos) return from;
    s.replace(at, from.size(), to);
  }
  for (std::string::size_type at = 0; (at = s.find("heartbeat_timeout_s: 3.0", at)) != std::string::npos;)
    s.replace(at, 24, "heartbeat_timeout_s: " + num(watchdog_s()));
  const std::string from = "brake: { control: true, release_s: 0.08, apply_s: 0.04 }";
  const std::string to = brake_control ? "brake: { control: true, release_s: 0.04, apply_s: 0.04 }"
                                       : "brake: { control: false }";
  int brakes = 0;
  for (std::string::size_type at = 0; (at = s.find(from, at)) != std::string::npos; ++brakes)
    s.replace(at, from.size(), to);
  if (brakes != 2) return from;
  std::ofstream(path) << s;
  return "";
}

// What the plant printed at exit for node (tools/aslpd/cmd_plant.cpp).
struct NodeFigures {
  unsigned stops = 0;
  double fall_rad = -1.0;
  double standstill_s = -1.0;
  bool moving = true;
};
NodeFigures node_figures(const std::string& log, int node) {
  NodeFigures f;
  const std::string key = "aslpd plant: node " + std::to_string(node) + ": ";
  for (auto p = log.find(key); p != std::string::npos; p = log.find(key, p + 1)) {
    if (std::sscanf(log.c_str() + p + key.size(), "%u stops, largest fall %lf rad, stop to standstill %lf s",
                    &f.stops, &f.fall_rad, &f.standstill_s) == 3) {
      const auto eol = log.find('\n', p);
      f.moving = log.substr(p, eol - p).find("still moving") != std::string::npos;
    }
  }
  return f;
}

// The VM's timing as the bus saw it: the largest gap between the master's heartbeats
// (0x77F), and between SYNCs once they run (1 ms nominal), in ms.
std::string bus_gaps(Monitor& mon) {
  double hb_max = 0, sync_max = 0, hb_last = -1, sync_last = -1;
  int syncs = 0;
  for (const auto& r : mon.snapshot()) {
    if (r.f.id == 0x77F) {
      if (hb_last >= 0 && r.t_s - hb_last > hb_max) hb_max = r.t_s - hb_last;
      hb_last = r.t_s;
    }
    if (r.f.id == 0x080) {
      if (sync_last >= 0 && r.t_s - sync_last > sync_max) sync_max = r.t_s - sync_last;
      sync_last = r.t_s;
      ++syncs;
    }
  }
  char b[160];
  std::snprintf(b, sizeof b, "  bus: %d SYNCs, max SYNC gap %.1f ms, max master heartbeat gap %.1f ms\n",
                syncs, 1e3 * sync_max, 1e3 * hb_max);
  return b;
}

// The plant's "wall clock:" and "stopped:" lines, for the report.
std::string plant_lines(const std::string& log) {
  std::string out;
  for (const char* k : {"aslpd plant: stopped:", "aslpd plant: wall clock:"}) {
    const auto p = log.find(k);
    if (p != std::string::npos) out += log.substr(p, log.find('\n', p) - p + 1);
  }
  return out;
}

// `aslpd run` spawned.
struct MasterRun {
  fs::path dir;
  pid_t pid = -1;
  std::string out() const { return slurp((dir / "run.stdout").string()); }
  std::string err() const { return slurp((dir / "run.stderr").string()); }
};
MasterRun start_run(const fs::path& dir, bool brake_control) {
  MasterRun r{dir};
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string w = write_config(dir / "arm.yaml", dir / "serial.profile", brake_control);
  EXPECT_EQ(w, "") << "the example changed: " << w;
  r.pid = spawn({ASLPD_CLI, "run", (dir / "arm.yaml").string(), "--out", (dir / "out").string()},
                (dir / "run.stdout").string(), (dir / "run.stderr").string());
  return r;
}

const std::vector<std::string> kWallPlant = {"--protocol", "cia402", "--nodes", "1,2", "--clock",
                                             "wall", "--brake-engage-s", "0.04"};

// A fresh bus monitor, wall-clock plant and master, up to the injection point. The VM may
// not get there: the master's own timing (measured: heartbeat gaps of 104-118 ms at tick 1
// under host load, see bus_gaps) trips the drives' 100 ms watchdogs during bring-up. Then
// the figures are printed and it is tried again, kAttempts times in all; false if none got
// there (the test then fails, saying the VM could not hold the watchdogs).
constexpr int kAttempts = 5;
struct Attempt {
  std::unique_ptr<Monitor> mon;
  std::unique_ptr<Plant> plant;
  MasterRun run;
};
bool start_until_injection(Attempt& a, const fs::path& dir, bool brake_control) {
  for (int k = 1; k <= kAttempts; ++k) {
    a.plant.reset();
    a.mon = std::make_unique<Monitor>();
    if (!a.mon->ok()) return false;
    a.plant = std::make_unique<Plant>(kWallPlant);
    if (!a.plant->ready()) return false;
    a.run = start_run(dir, brake_control);
    if (a.run.pid <= 0) return false;
    if (wait_syncs(*a.mon, kInjectAtSync, a.run.pid)) return true;
    wait_exit(a.run.pid, 30.0);
    std::printf("attempt %d of %d: the master stopped before the injection (VM timing):\n%s%s",
                k, kAttempts, bus_gaps(*a.mon).c_str(), a.run.err().c_str());
    a.plant->stop();
    std::printf("%s", plant_lines(slurp(a.plant->log())).c_str());
  }
  return false;
}


// Scenario 1. Real failures it could catch: drives (or their configuration by the master:
// 0x6007, 0x1016, 0x1400:5) that do not stop an arm whose master died; a reaction that drops
// the torque at once or never; a brake that is never applied after a dead master (the
// drive's latch at power-off); watchdog times too long for the arm (the fall bound).
void killed_master(bool brake_control) {
  Attempt a;
  ASSERT_TRUE(start_until_injection(
      a, fs::path("/tmp/aslpd_hil_wall_kill") / (brake_control ? "master" : "drive"), brake_control))
      << "the VM could not hold 100 ms watchdogs at 1 kHz up to the injection point";
  Monitor& mon = *a.mon;
  Plant& plant = *a.plant;
  MasterRun& run = a.run;
  kill(run.pid, SIGKILL);
  EXPECT_EQ(wait_exit(run.pid, 30.0), 128 + SIGKILL);
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));  // the drives' stop runs
  plant.stop();
  const std::string log = slurp(plant.log());
  std::printf("killed master, %s brake:\n%s%s", brake_control ? "master-owned" : "drive-owned",
              plant_lines(log).c_str(), bus_gaps(mon).c_str());
  EXPECT_NE(log.find("aslpd plant: node 1: fault"), std::string::npos) << log;
  EXPECT_NE(log.find("aslpd plant: node 2: fault"), std::string::npos) << log;
  for (int node = 1; node <= 2; ++node) {
    const NodeFigures f = node_figures(log, node);
    std::printf("  node %d: fall %.4f rad, stop to standstill %.3f s%s\n", node, f.fall_rad,
                f.standstill_s, f.moving ? " (still moving)" : "");
    EXPECT_GE(f.stops, 1u);
    EXPECT_FALSE(f.moving) << "node " << node << ": nothing holds the arm";
    // Bound from first principles: the stop lasts the ramp (at most the torque in force,
    // < 0x6072 = 3000 per mille, at 0x6087 = 10000 per mille/s: 0.3 s; the run's torques stay
    // below 165 N m = 825 per mille: 0.083 s) plus the brake's 0.04 s; the arm moves at most
    // 6 rad/s (the guard) plus gravity's ~20 rad/s^2 over that: 6 x 0.13 + 10 x 0.13^2 < 1.
    EXPECT_GT(f.fall_rad, 0.0);
    EXPECT_LT(f.fall_rad, 1.0);
    EXPECT_LT(f.standstill_s, 0.3 + kBrakeEngage_s + 0.01);
  }
}

TEST(HilWallClock, KilledMasterDrivesStopTheArmMasterOwnedBrake) { killed_master(true); }
TEST(HilWallClock, KilledMasterDrivesStopTheArmDriveOwnedBrake) { killed_master(false); }

// Scenario 3. Real failures it could catch: a master that resumes after a stall longer than
// the drives' watchdogs and carries on (or learns from the broken iteration, committing its
// torque profile) although the drives have stopped the arm under it; drives whose watchdogs
// do not fire on a frozen master.
TEST(HilWallClock, StalledMasterTheDrivesActTheMasterStopsNothingLearned) {
  Attempt a;
  ASSERT_TRUE(start_until_injection(a, "/tmp/aslpd_hil_wall_stall", true))
      << "the VM could not hold 100 ms watchdogs at 1 kHz up to the injection point";
  Monitor& mon = *a.mon;
  Plant& plant = *a.plant;
  MasterRun& run = a.run;
  kill(run.pid, SIGSTOP);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  kill(run.pid, SIGCONT);
  const int rc = wait_exit(run.pid, 60.0);
  plant.stop();
  const std::string log = slurp(plant.log());
  const std::string out = run.out(), err = run.err();
  std::printf("stalled master: exit %d\n--- run stderr\n%s--- run stdout (tail)\n%s\n%s%s", rc,
              err.c_str(), out.substr(out.size() > 3000 ? out.size() - 3000 : 0).c_str(),
              plant_lines(log).c_str(), bus_gaps(mon).c_str());
  EXPECT_NE(rc, 0) << "the master carried on after the stall";
  EXPECT_NE(rc, -1) << "the master did not end";
  // ... and says why: its own stall check (longer than the drives' RPDO deadline), or what
  // the drives did about it (heartbeat / RPDO-timeout EMCY), or the TPDOs that stopped.
  bool reported = false;
  for (const char* why : {"stalled", "0x8130", "0x8250", "TPDO of this SYNC missing"})
    reported = reported || err.find(why) != std::string::npos;
  EXPECT_TRUE(reported) << err;
  // The drives acted: their watchdogs fired (heartbeat and/or RPDO timeouts in "stopped:").
  unsigned long long hb = 0, rpdo = 0;
  const auto p = log.find("EMCY, ");
  ASSERT_NE(p, std::string::npos) << log;
  ASSERT_EQ(std::sscanf(log.c_str() + p, "EMCY, %llu heartbeat and %llu RPDO timeouts", &hb, &rpdo), 2)
      << log.substr(p, 80);
  EXPECT_GE(hb + rpdo, 1u);
  EXPECT_NE(log.find("aslpd plant: node 1: fault"), std::string::npos);
  // Nothing learned from iteration 0: no profile saved (none on disk), no row for it.
  EXPECT_EQ(out.find("\n   0    1.0"), std::string::npos) << out;
  EXPECT_NE(out.find(", 0 saved"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(run.dir / "serial.profile"));
  const std::string csv = slurp((run.dir / "out" / "iterations.csv").string());
  int rows = 0;
  for (char c : csv) rows += c == '\n';
  EXPECT_EQ(rows, 1) << csv;  // the header only
}

}  // namespace
