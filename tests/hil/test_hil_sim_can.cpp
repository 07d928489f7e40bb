// HIL over a real vcan0 (natively or in the throwaway VM, via
// tools/vm/with-vcan.sh): the controller (this process) and the virtual plant
// (`aslpd plant`, its own process) in lockstep over the sim protocol.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "aslpd/hal/sim_socket.hpp"
#include "aslpd/socketcan/socket_can_bus.hpp"
#include "hil_support.hpp"
#include "serial_study.hpp"

namespace aslpd {
namespace {

using hil::iface;
using hil::spawn;

// The virtual plant of the serial arm (sim protocol), serving once constructed.
struct Plant : hil::Plant {
  Plant() : hil::Plant({"--robot", "serial"}) {}
};

// Configures a study over vcan, retrying while the plant process starts up.
bool configure_over_vcan(tools::SerialStudy& s, tools::SerialStudyConfig cfg) {
  cfg.backend = tools::Backend::kSimCan;
  cfg.iface = iface();
  cfg.trace_iterations.clear();
  std::string err;
  for (int attempt = 0; attempt < 50; ++attempt) {
    err = s.configure(cfg);
    if (err.empty()) return true;
    if (!s.bus_unavailable()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ADD_FAILURE() << "no virtual plant on " << iface() << ": " << err;
  return false;
}

std::vector<IterationReport> in_process(tools::SerialStudyConfig cfg) {
  tools::SerialStudy s;
  cfg.trace_iterations.clear();
  EXPECT_EQ(s.configure(cfg), "");
  std::vector<IterationReport> r;
  for (int j = 0; j < cfg.iterations; ++j) r.push_back(s.run_iteration(j));
  return r;
}

// float32 values on the wire: every cell within 0.1 % of the in-process run.
constexpr double kRel = 1e-3;

void expect_same(const std::vector<IterationReport>& a, const std::vector<IterationReport>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t j = 0; j < a.size(); ++j) {
    ASSERT_EQ(a[j].result, Code::kOk) << "iteration " << j << ": " << to_string(a[j].result);
    for (int i = 0; i < 2; ++i) {
      EXPECT_NEAR(a[j].metrics.max_abs_e_rad[i], b[j].metrics.max_abs_e_rad[i],
                  kRel * b[j].metrics.max_abs_e_rad[i])
          << "iteration " << j << " joint " << i + 1;
      EXPECT_NEAR(a[j].metrics.max_abs_edot_rad_s[i], b[j].metrics.max_abs_edot_rad_s[i],
                  kRel * b[j].metrics.max_abs_edot_rad_s[i])
          << "iteration " << j << " joint " << i + 1;
    }
  }
}

TEST(HilSimCan, Table1OverVcanEqualsInProcess) {
  Plant plant;
  ASSERT_GT(plant.pid(), 0);
  ASSERT_TRUE(plant.ready()) << hil::slurp(plant.log());
  tools::SerialStudyConfig cfg{};  // the paper's run: iterations 0..8 at 4 kHz
  tools::SerialStudy s;
  ASSERT_TRUE(configure_over_vcan(s, cfg));
  std::vector<IterationReport> over;
  const auto t0 = std::chrono::steady_clock::now();
  for (int j = 0; j < cfg.iterations; ++j) over.push_back(s.run_iteration(j));
  const double run_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  expect_same(over, in_process(cfg));
  simproto::Ack a{};
  ASSERT_EQ(s.sim_can_hal()->query_plant(a), Code::kOk);
  EXPECT_EQ(a.ticks_stepped, 9u * 20000u);
  EXPECT_EQ(a.rejected_length + a.rejected_unknown + a.rejected_stale + a.rejected_joints, 0u);
  RecordProperty("lockstep_ticks_per_s", std::to_string(static_cast<long>(180000.0 / run_s)));
  std::printf("lockstep over %s: %.0f ticks/s (%.1f us per tick)\n", iface(), 180000.0 / run_s,
              1e6 * run_s / 180000.0);
}

TEST(HilSimCan, FloodOfMalformedAndForeignFramesChangesNothing) {
  Plant plant;
  ASSERT_GT(plant.pid(), 0);
  ASSERT_TRUE(plant.ready()) << hil::slurp(plant.log());
  tools::SerialStudyConfig cfg{};
  cfg.rate_hz = 1000.0;
  cfg.iterations = 4;
  // The flood stalls a software-emulated VM for longer than the default 0.5 s
  // now and then; this test is about what the frames do, not about deadlines.
  cfg.reply_timeout_s = 5.0;
  tools::SerialStudy s;
  ASSERT_TRUE(configure_over_vcan(s, cfg));

  // cangen on the protocol's own ids with random lengths and data (FD), and on
  // random ids: 3 x 4000 frames, plus 2000 frames of our own.
  std::vector<pid_t> gens;
  for (const char* id : {"100", "101"}) {
    gens.push_back(spawn({"cangen", iface(), "-f", "-I", id, "-L", "r", "-D", "r", "-g", "0.3", "-n",
                          "4000"}));
  }
  gens.push_back(spawn({"cangen", iface(), "-m", "-I", "r", "-L", "r", "-D", "r", "-g", "0.3", "-n",
                        "4000"}));
  for (pid_t g : gens) ASSERT_GT(g, 0) << "cangen (can-utils) missing";
  std::atomic<bool> done{false};
  std::atomic<long> own_sent{0};
  std::thread own([&] {
    socketcan::SocketCanBus io;
    socketcan::OpenText text{};
    if (io.open(iface(), hal::sim_socket_options(hal::SimSide::kPlant), &text) !=
        socketcan::Status::kOk) {
      return;
    }
    const double tau[2] = {500.0, 500.0};
    const double one[1] = {500.0};
    for (std::uint32_t i = 0; i < 2000 && !done; ++i) {
      // Ticks far from any this run reaches: a "future" tick the plant might
      // reach while the flood lasts would be a valid command, not a malformed one.
      constexpr std::uint8_t kFd = hal::can_flag::kFd;
      hal::CanFrame f = (i % 4 == 0)   ? simproto::encode_torque(0x80000000u + i, tau, 2)  // stale tick
                        : (i % 4 == 1) ? simproto::encode_torque(i, one, 1)  // joint missing
                        : (i % 4 == 2) ? hal::CanFrame{0x10B, 5, kFd, {}}    // unknown command
                                       : hal::CanFrame{simproto::kIdTorque, 3, kFd, {}};  // short
      if (io.send(f, io.now_ns() + 10'000'000) == hal::BusResult::kOk) ++own_sent;
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
  });
  std::vector<IterationReport> over;
  for (int j = 0; j < cfg.iterations; ++j) over.push_back(s.run_iteration(j));
  done = true;
  own.join();
  int gen_ok = 0;
  for (pid_t g : gens) {
    int st = 0;
    waitpid(g, &st, 0);  // cangen -n ends by itself
    gen_ok += WIFEXITED(st) && WEXITSTATUS(st) == 0;
  }
  EXPECT_EQ(gen_ok, 3);
  expect_same(over, in_process(cfg));
  simproto::Ack a{};
  ASSERT_EQ(s.sim_can_hal()->query_plant(a), Code::kOk);
  const std::uint32_t rejected =
      a.rejected_length + a.rejected_unknown + a.rejected_stale + a.rejected_joints;
  std::printf("flood: %ld own frames + 12000 cangen; plant rejected %u (length %u, unknown %u, "
              "stale %u, joints %u); controller ignored %llu stale, %llu malformed\n",
              own_sent.load(), rejected, a.rejected_length, a.rejected_unknown, a.rejected_stale,
              a.rejected_joints,
              static_cast<unsigned long long>(s.sim_can_hal()->counters().rejected_stale),
              static_cast<unsigned long long>(s.sim_can_hal()->counters().rejected_malformed));
  EXPECT_EQ(a.ticks_stepped, 4u * 5000u);
  // Every cangen 0x100 frame and every own frame reaches the plant and is refused
  // (a random frame passing every check is a 1e-12 event); allow the kernel's
  // receive-buffer drops under the flood some slack.
  EXPECT_GE(rejected, static_cast<std::uint32_t>(0.9 * static_cast<double>(4000 + own_sent.load())));
  EXPECT_GE(s.sim_can_hal()->counters().rejected_malformed + s.sim_can_hal()->counters().rejected_stale,
            3600u);
}

TEST(HilSimCan, PlantThatStopsAnsweringIsDetectedAndStopped) {
  Plant plant;
  ASSERT_GT(plant.pid(), 0);
  ASSERT_TRUE(plant.ready()) << hil::slurp(plant.log());
  tools::SerialStudyConfig cfg{};
  cfg.rate_hz = 1000.0;
  cfg.iterations = 1;
  cfg.reply_timeout_s = 0.2;  // the stated deadline
  tools::SerialStudy s;
  ASSERT_TRUE(configure_over_vcan(s, cfg));
  // The plant hangs mid-run: frozen once the controller's torque command of tick 1000 is on
  // the bus (seen by a socket of the test's own), not after a time that a fast host (native
  // vcan: the whole iteration in ~0.1 s) or a slow one could put outside the run.
  socketcan::SocketCanBus watch;
  socketcan::OpenText text{};
  ASSERT_EQ(watch.open(iface(), hal::sim_socket_options(hal::SimSide::kPlant), &text),
            socketcan::Status::kOk)
      << text.c_str();
  std::atomic<bool> frozen{false};
  std::thread freezer([&] {
    const std::int64_t until = watch.now_ns() + 120'000'000'000;  // a loaded VM: 2 min at most
    hal::CanFrame f{};
    while (watch.now_ns() < until) {
      if (watch.receive(f, watch.now_ns() + 20'000'000) != hal::BusResult::kOk) continue;
      std::uint32_t tick = 0;
      double tau[2] = {};
      if (simproto::decode_torque(f, 2, tick, tau) == simproto::Reject::kNone && tick >= 1000) {
        kill(plant.pid(), SIGSTOP);
        frozen = true;
        return;
      }
    }
  });
  const auto t0 = std::chrono::steady_clock::now();
  const IterationReport rep = s.run_iteration(0);
  const double s_run = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  freezer.join();
  kill(plant.pid(), SIGCONT);
  ASSERT_TRUE(frozen) << "tick 1000 was never commanded";
  EXPECT_EQ(rep.result, Code::kHalTimeout);
  // Frozen once tick 1000 was commanded (the signal lands some ticks later: the watcher
  // reads a queue behind the lockstep pair), and well inside the 5000-tick iteration.
  EXPECT_GT(rep.fault.tick, 1000);
  EXPECT_LT(rep.fault.tick, 5000);
  EXPECT_TRUE(s.sim_can_hal()->safe_stopped());
  EXPECT_EQ(s.controller().store().committed_iterations(), 0);  // nothing learned from it
  std::printf("plant frozen: detected at tick %lld after %.2f s of run (deadline 0.2 s)\n",
              static_cast<long long>(rep.fault.tick), s_run);
}

}  // namespace
}  // namespace aslpd
