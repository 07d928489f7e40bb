// HIL over a real vcan0 (natively or in the throwaway VM, via tools/vm/with-vcan.sh): the
// CiA 402 master (this process, or `aslpd reproduce serial --backend cia402`) and two
// virtual drives (`aslpd plant --protocol cia402 --nodes 1,2`, its own process).
// A monitor socket records the bus; its checks decode the frames by hand. The last test keeps
// a `candump -L` artefact of the bus in the build tree and checks `aslpd decode` reads it.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "aslpd/cia402/cia402_hal.hpp"
#include "aslpd/cia402/socket_options.hpp"
#include "aslpd/socketcan/socket.hpp"
#include "aslpd/socketcan/socket_can_bus.hpp"
#include "hil_support.hpp"
#include "paper_values.hpp"
#include "serial_study.hpp"

namespace aslpd {
namespace {

using hil::iface;
using hil::Monitor;
using hil::Plant;
using hil::slurp;
using hil::spawn;
using hil::wait_exit;

bool is(const hal::CanFrame& f, std::uint32_t id, std::initializer_list<int> bytes) {
  if (f.id != id || f.len != bytes.size()) return false;
  std::size_t i = 0;
  for (int b : bytes) {
    if (f.data[i++] != b) return false;
  }
  return true;
}

TEST(HilCia402, BringUpOfTwoDrivesToOperationEnabledAndOrderlyShutdown) {
  Monitor mon;
  ASSERT_TRUE(mon.ok()) << "no " << iface();
  Plant plant;
  ASSERT_GT(plant.pid(), 0);
  ASSERT_TRUE(plant.ready()) << slurp(plant.log());
  socketcan::SocketCanBus bus;
  socketcan::OpenText text{};
  ASSERT_EQ(bus.open(iface(), cia402::socket_options(cia402::SocketSide::kMaster), &text), socketcan::Status::kOk) << text.c_str();
  cia402::Cia402Hal hal(bus, tools::paper_cia402_config());
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  const auto t0 = std::chrono::steady_clock::now();
  const Code c = hal.activate();
  char msg[256];
  ASSERT_EQ(c, Code::kOk) << cia402::format_fault(hal.fault(), msg, sizeof msg);
  const double bring_up_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (int d = 0; d < 2; ++d) {
    EXPECT_EQ(hal.info(d).mode_display, 10);
    EXPECT_EQ(hal.info(d).state, cia402::PowerState::kOperationEnabled);
  }
  // On the wire, decoded by hand: boot-ups after our reset communication, NMT start, the
  // statusword events 0x1237 (operation enabled, remote, follows command).
  for (std::uint32_t n : {1u, 2u}) {
    EXPECT_TRUE(mon.wait_for([&](const hal::CanFrame& f) { return is(f, 0x700 + n, {0x00}); }, 1.0)) << n;
    EXPECT_TRUE(mon.wait_for([&](const hal::CanFrame& f) { return is(f, 0x000, {0x01, static_cast<int>(n)}); }, 1.0));
    EXPECT_TRUE(mon.wait_for([&](const hal::CanFrame& f) { return is(f, 0x280 + n, {0x37, 0x12}); }, 1.0)) << n;
  }
  ASSERT_EQ(hal.deactivate(), Code::kOk);
  for (std::uint32_t n : {1u, 2u}) {
    // Switch on disabled (0x0240) by event, then heartbeats saying "stopped" (0x04).
    EXPECT_TRUE(mon.wait_for([&](const hal::CanFrame& f) { return is(f, 0x280 + n, {0x40, 0x02}); }, 1.0)) << n;
    EXPECT_TRUE(mon.wait_for([&](const hal::CanFrame& f) { return is(f, 0x700 + n, {0x04}); }, 1.0)) << n;
  }
  std::printf("bring-up of 2 drives over %s: %.3f s, %llu SDO transfers\n", iface(), bring_up_s,
              static_cast<unsigned long long>(hal.counters().sdo_requests));
}

double cell(const IterationReport& r, int row) {
  switch (row) {
    case 0: return r.metrics.max_abs_e_rad[0];
    case 1: return r.metrics.max_abs_e_rad[1];
    case 2: return r.metrics.max_abs_edot_rad_s[0];
    default: return r.metrics.max_abs_edot_rad_s[1];
  }
}

TEST(HilCia402, NineIterationsAt1kHzEqualTheInProcessRunWithinTheResolution) {
  tools::SerialStudyConfig cfg{};
  cfg.rate_hz = 1000.0;
  cfg.iterations = 9;
  cfg.trace_iterations.clear();
  tools::SerialStudyConfig inproc = cfg;
  inproc.actuation_delay_ticks = 1;
  inproc.sensor = tools::cia402_equivalent_sensor(tools::paper_cia402_config());
  tools::SerialStudy ref;
  ASSERT_EQ(ref.configure(inproc), "");
  std::vector<IterationReport> b;
  for (int j = 0; j < 9; ++j) b.push_back(ref.run_iteration(j));
  tools::SerialStudyConfig ideal = cfg;  // the plain ZOH reference, no delay, no quantisation
  tools::SerialStudy zoh;
  ASSERT_EQ(zoh.configure(ideal), "");
  std::vector<IterationReport> z;
  for (int j = 0; j < 9; ++j) z.push_back(zoh.run_iteration(j));

  Plant plant;
  ASSERT_GT(plant.pid(), 0);
  ASSERT_TRUE(plant.ready()) << slurp(plant.log());
  cfg.backend = tools::Backend::kCia402;
  cfg.iface = iface();
  cfg.cia402 = tools::paper_cia402_config();
  tools::SerialStudy over;
  std::string err;
  for (int attempt = 0; attempt < 5; ++attempt) {
    err = over.configure(cfg);
    if (err.empty() || !over.bus_unavailable()) break;
  }
  ASSERT_EQ(err, "");
  std::vector<IterationReport> a;
  const auto t0 = std::chrono::steady_clock::now();
  char msg[256];
  std::string first_fault;
  for (int j = 0; j < 9; ++j) {
    a.push_back(over.run_iteration(j));
    if (a.back().result != Code::kOk && first_fault.empty()) {
      first_fault = cia402::format_fault(over.cia402_hal()->fault(), msg, sizeof msg);
    }
  }
  const double run_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double lsb_q = tools::paper_cia402_config().drive[0].scale.position_lsb_rad();
  const double lsb_v = tools::paper_cia402_config().drive[0].scale.velocity_lsb_rad_s();
  std::printf("\nserial arm at 1 kHz: CiA 402 over %s vs in-process (1-tick delay, 0.2 N m, 2^20 "
              "increments, increments/s) vs plain ZOH\n%4s %-15s %12s %12s %12s %8s\n",
              iface(), "iter", "cell", "cia402", "in-process", "ZOH", "paper");
  for (int j = 0; j < 9; ++j) {
    ASSERT_EQ(a[static_cast<std::size_t>(j)].result, Code::kOk)
        << "iteration " << j << ": " << first_fault;
    for (int row = 0; row < 4; ++row) {
      const double x = cell(a[static_cast<std::size_t>(j)], row);
      const double y = cell(b[static_cast<std::size_t>(j)], row);
      const double lsb = row < 2 ? lsb_q : lsb_v;
      EXPECT_NEAR(x, y, 2.0 * lsb) << "iteration " << j << " " << paper::kTable1Rows[row];
      double p = -1.0;
      for (int c = 0; c < 5; ++c) {
        if (paper::kTable1Iterations[c] == j) p = paper::kTable1[row][c];
      }
      std::printf("%4d %-15s %12.6g %12.6g %12.6g %8.4g\n", j, paper::kTable1Rows[row], x, y,
                  cell(z[static_cast<std::size_t>(j)], row), p);
    }
  }
  const auto& cnt = over.cia402_hal()->counters();
  EXPECT_GE(cnt.tpdos_received, 9u * 5000u * 2u);  // + the SYNC-5000 samples drained at each reset
  EXPECT_EQ(cnt.stale_or_duplicate + cnt.malformed, 0u);
  std::printf("lockstep over %s: %.1f s for 45 000 SYNC periods (%.0f us per period); bus load "
              "%d bits/cycle = %.1f %% of 1 Mbit/s at 1 kHz\n",
              iface(), run_s, 1e6 * run_s / 45000.0, over.cia402_hal()->bus_load().bits_per_cycle,
              100.0 * over.cia402_hal()->bus_load().load);
  EXPECT_EQ(over.cia402_hal()->deactivate(), Code::kOk);
}

TEST(HilCia402, DriveFaultMidRunStopsEveryDriveAndTheCliFailsNamingIt) {
  Monitor mon;
  ASSERT_TRUE(mon.ok());
  Plant plant({"--protocol", "cia402", "--nodes", "1,2", "--fault", "fault", "--fault-node", "1",
               "--fault-step", "7500"});
  ASSERT_GT(plant.pid(), 0);
  ASSERT_TRUE(plant.ready()) << slurp(plant.log());
  const std::string log = "/tmp/aslpd_hil_cia402_fault.log";
  const pid_t cli =
      spawn({ASLPD_CLI, "reproduce", "serial", "--backend", "cia402", "--iface", iface(),
             "--rate-hz", "1000", "--iterations", "3", "--out", "/tmp/aslpd_hil_cia402_out"},
            {}, log);
  ASSERT_GT(cli, 0);
  const int rc = wait_exit(cli);
  const std::string err = slurp(log);
  EXPECT_EQ(rc, 3) << err;
  EXPECT_NE(err.find("drive 1 (node 1, joint 1): EMCY 0x2310 (continuous over-current"), std::string::npos) << err;
  EXPECT_NE(err.find("the feedforward of iteration 0 is kept"), std::string::npos) << err;
  // On the wire: EMCY 0x2310 of node 1, node 1's statusword fault (0x0208), node 2's quick
  // stop (RPDO 0x202, controlword 0x0002; its target torque is the holding torque, not 0)
  // with at most one SYNC between, then 0x0240.
  const auto recs = mon.snapshot();
  std::size_t emcy = recs.size(), stop = recs.size();
  for (std::size_t i = 0; i < recs.size(); ++i) {
    if (emcy == recs.size() && is(recs[i].f, 0x081, {0x10, 0x23, 0x03, 0, 0, 0, 0, 0})) emcy = i;
    if (emcy < recs.size() && stop == recs.size() && recs[i].f.id == 0x202 && recs[i].f.len == 4 &&
        recs[i].f.data[0] == 0x02 && recs[i].f.data[1] == 0x00) {
      stop = i;
    }
  }
  ASSERT_LT(emcy, recs.size()) << "no EMCY on the bus";
  ASSERT_LT(stop, recs.size()) << "no quick stop for node 2";
  int syncs = 0;
  for (std::size_t i = emcy; i < stop; ++i) syncs += recs[i].f.id == 0x080 ? 1 : 0;
  EXPECT_LE(syncs, 1);
  bool sw_fault = false, sw_stopped = false;
  for (std::size_t i = emcy; i < recs.size(); ++i) {
    sw_fault = sw_fault || is(recs[i].f, 0x281, {0x08, 0x02});
    sw_stopped = sw_stopped || is(recs[i].f, 0x282, {0x40, 0x02});
  }
  EXPECT_TRUE(sw_fault);
  EXPECT_TRUE(sw_stopped);
  std::printf("fault: EMCY -> quick stop of node 2 after %d SYNC(s), %.2f ms\n", syncs,
              1e3 * (recs[stop].t_s - recs[emcy].t_s));
}

TEST(HilCia402, KillingTheMasterMakesTheDrivesStopByThemselves) {
  Monitor mon;
  ASSERT_TRUE(mon.ok());
  Plant plant;
  ASSERT_GT(plant.pid(), 0);
  ASSERT_TRUE(plant.ready()) << slurp(plant.log());
  const pid_t cli =
      spawn({ASLPD_CLI, "reproduce", "serial", "--backend", "cia402", "--iface", iface(),
             "--rate-hz", "1000", "--iterations", "9", "--out", "/tmp/aslpd_hil_cia402_kill"},
            {}, "/tmp/aslpd_hil_cia402_kill.log");
  ASSERT_GT(cli, 0);
  // Running: wait for a few hundred TPDO1s, then SIGKILL (no clean-up code runs).
  int seen = 0;
  ASSERT_TRUE(mon.wait_for([&](const hal::CanFrame& f) { seen += f.id == 0x181; return seen > 300; }, 30.0));
  kill(cli, SIGKILL);
  const double t_kill = hil::now_s();
  wait_exit(cli);
  // Each drive: EMCY (0x8250 RPDO timeout or 0x8130 heartbeat) and statusword fault.
  for (std::uint32_t n : {1u, 2u}) {
    EXPECT_TRUE(mon.wait_for([&](const hal::CanFrame& f) {
      return f.id == 0x080 + n && f.len == 8 && ((f.data[0] == 0x50 && f.data[1] == 0x82) || (f.data[0] == 0x30 && f.data[1] == 0x81));
    }, 10.0)) << "node " << n;
    EXPECT_TRUE(mon.wait_for([&](const hal::CanFrame& f) { return is(f, 0x280 + n, {0x08, 0x02}); }, 10.0)) << n;
  }
  const auto recs = mon.snapshot();
  double t_emcy = 0.0, t_last_sync = 0.0;
  for (const auto& r : recs) {
    if (r.f.id == 0x080 && r.f.len == 0 && r.t_s <= t_kill + 0.05) t_last_sync = r.t_s;
    if (t_emcy == 0.0 && r.f.id == 0x081 && r.f.len == 8 && r.t_s > t_kill - 0.1) t_emcy = r.t_s;
  }
  std::printf("master killed: drive 1 EMCY %.3f s after the last SYNC (RPDO event timer %.1f s)\n",
              t_emcy - t_last_sync, tools::paper_cia402_config().rpdo_timeout_s);
  EXPECT_GT(t_emcy - t_last_sync, 0.9 * tools::paper_cia402_config().rpdo_timeout_s);
}

// The artefact: the bus of a bring-up, a few lockstep ticks and a shutdown recorded with
// Sockets receiving every frame of iface: its lines in the kernel's /proc/net/can/rcvlist_all
// (one per unfiltered raw socket bound to it).
int receivers_on(const char* iface) {
  std::istringstream in(hil::slurp("/proc/net/can/rcvlist_all"));
  int n = 0;
  for (std::string line; std::getline(in, line);) {
    std::istringstream words(line);
    std::string first;
    words >> first;
    n += first == iface ? 1 : 0;
  }
  return n;
}

// `candump -L` (can-utils) into the build tree, and `aslpd decode` reading all of it.
TEST(HilCia402, CandumpArtefactOfABringUpDecodesAsCanopen) {
  const std::string dir = ASLPD_ARTEFACT_DIR;
  const std::string log = dir + "/hil-cia402.candump.log";
  // The plant starts first: until the master's first frame the bus is silent, and candump's
  // -T counts silence. With candump first, the silence lasted as long as the plant's start-up:
  // 1 s, then 5 s, were too short in CI (an ASan-built plant in the emulated VM; empty logs).
  // -r: a receive buffer for the whole run, so a VM starved by host load drops nothing;
  // -T: candump ends by itself after 5 s of silence, once it has drained its socket (a signal
  // would end it with frames still queued). From the master's first frame to the end of the
  // drives' "stopped" heartbeats the bus is never silent for more than 0.3 s.
  pid_t dump = -1;
  {
    Plant plant;
    ASSERT_GT(plant.pid(), 0);
    ASSERT_TRUE(plant.ready()) << slurp(plant.log());
    const int receivers_before = receivers_on(iface());
    dump = spawn({"candump", "-L", "-r", "8388608", "-T", "5000", iface()}, log,
                 dir + "/hil-cia402.candump.stderr");
    ASSERT_GT(dump, 0) << "cannot start candump (can-utils; tools/install-deps.sh installs it)";
    // Started is not listening: wait until its socket is on the kernel's receive list (an
    // unfiltered raw socket joins rcvlist_all), or the bring-up's first frames are not in the log.
    ASSERT_TRUE(hil::poll_until([&] { return receivers_on(iface()) > receivers_before; }, 60.0))
        << "candump never opened its socket on " << iface();
    socketcan::SocketCanBus bus;
    socketcan::OpenText text{};
    ASSERT_EQ(bus.open(iface(), cia402::socket_options(cia402::SocketSide::kMaster), &text), socketcan::Status::kOk)
        << text.c_str();
    cia402::Cia402Hal hal(bus, tools::paper_cia402_config());
    ASSERT_EQ(hal.configure(1e-3), Code::kOk);
    char msg[256];
    ASSERT_EQ(hal.activate(), Code::kOk) << cia402::format_fault(hal.fault(), msg, sizeof msg);
    JointVector q0, v0, tau;
    q0.resize(2);
    v0.resize(2);
    tau.resize(2);
    for (int i = 0; i < 2; ++i) q0(i) = v0(i) = tau(i) = 0.0;
    ASSERT_EQ(hal.prepare_iteration(q0, v0), Code::kOk)
        << cia402::format_fault(hal.fault(), msg, sizeof msg);
    for (Tick k = 0; k < 20; ++k) {
      hal::JointState s{};
      ASSERT_EQ(hal.read_state(k, s), Code::kOk)
          << k << ": " << cia402::format_fault(hal.fault(), msg, sizeof msg);
      ASSERT_EQ(hal.write_torque(k, tau), Code::kOk) << k;
    }
    ASSERT_EQ(hal.deactivate(), Code::kOk);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the drives' "stopped" heartbeats
  }  // the plant ends: the bus goes quiet
  int status = 0;
  pid_t done = 0;
  for (int i = 0; i < 600 && done == 0; ++i) {  // up to 60 s in a loaded VM
    done = waitpid(dump, &status, WNOHANG);
    if (done == 0) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  if (done == 0) {
    kill(dump, SIGINT);
    waitpid(dump, &status, 0);
  }
  EXPECT_NE(done, 0) << "candump -T 5000 did not end by itself on a quiet bus";
  EXPECT_TRUE(WIFEXITED(status)) << slurp(dir + "/hil-cia402.candump.stderr");
  const std::string decoded = dir + "/hil-cia402.decoded.txt";
  const pid_t dec = spawn({ASLPD_CLI, "decode", log, "--nodes", "1,2"}, decoded,
                          dir + "/hil-cia402.decode.stderr");
  ASSERT_GT(dec, 0);
  const int rc = wait_exit(dec);
  const std::string summary = slurp(dir + "/hil-cia402.decode.stderr");
  EXPECT_EQ(rc, 0) << summary;
  EXPECT_NE(summary.find(" 0 malformed lines, 0 blank"), std::string::npos) << summary;
  const std::string text = slurp(decoded);
  for (
      const char* want :
      {"NMT reset communication node 1", "NMT reset communication node 2", "boot-up node 1", "boot-up node 2", "NMT start node 1",
       "NMT start node 2", "SDO request node 1: upload 0x1000:00 (device type)",
       "SDO reply node 2: upload 0x1000:00 (device type) = 0x00020192 (131474)",
       "SDO request node 1: download 0x1400:01 (RPDO communication parameter, COB-ID) = 0x80000201",
       "SDO reply node 2: download ok 0x1A00:00 (TPDO mapping parameter, number of mapped objects)",
       "SDO request node 2: download 0x6040:00 (controlword) = 0x000F (15) enable operation",
       "TPDO2 node 1: statusword 0x1237 (operation enabled)", "SYNC\n",
       "TPDO1 node 2: position actual value ",
       "RPDO1 node 1: controlword 0x000F (enable operation), target torque 0 per mille",
       "TPDO2 node 2: statusword 0x0240 (switch on disabled)", "NMT stop node 1",
       "heartbeat node 1: stopped"}) {
    EXPECT_NE(text.find(want), std::string::npos) << "not in " << decoded << ": " << want;
  }
  std::printf("artefact %s decoded into %s:\n%s", log.c_str(), decoded.c_str(), summary.c_str());
}

}  // namespace
}  // namespace aslpd
