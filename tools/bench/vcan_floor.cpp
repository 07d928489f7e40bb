#include "vcan_floor.hpp"

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <thread>

#include "aslpd/cia402/canopen.hpp"
#include "aslpd/cia402/socket_options.hpp"
#include "aslpd/hal/sim_socket.hpp"
#include "aslpd/sim/sim_protocol.hpp"
#include "aslpd/socketcan/socket_can_bus.hpp"

extern char** environ;

namespace aslpd::bench {
namespace {

namespace sp = simproto;
constexpr std::int64_t kFrameDeadlineNs = 2'000'000'000;  // generous: the VM stalls under load

// The echo side of the sim-protocol floor (child process): announce, then
// answer every TORQUE-sized frame with a STATE-sized one until told to stop
// or idle for the deadline.
[[noreturn]] void sim_echo(const char* iface, int joints, std::size_t cycles) {
  socketcan::SocketCanBus io;
  if (io.open(iface, hal::sim_socket_options(hal::SimSide::kPlant), nullptr) != socketcan::Status::kOk) _exit(3);
  hal::CanFrame reply{};
  reply.id = sp::kIdState;
  reply.len = sp::state_len(joints);
  // Every sim-protocol frame is FD (sim_protocol.cpp); a 24-byte frame without the flag is
  // refused as invalid before it reaches the kernel, and the echo never came up.
  reply.flags = hal::can_flag::kFd;
  // Ready: the parent starts timing only once this side is bound.
  if (io.send(reply, io.now_ns() + kFrameDeadlineNs) != hal::BusResult::kOk) _exit(4);
  hal::CanFrame in{};
  for (std::size_t i = 0; i < cycles; ++i) {
    const std::int64_t dl = io.now_ns() + kFrameDeadlineNs;
    if (io.receive(in, dl) != hal::BusResult::kOk) _exit(5);
    if (io.send(reply, dl) != hal::BusResult::kOk) _exit(6);
  }
  _exit(0);
}

}  // namespace

std::int64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

std::string sim_lockstep_floor(const char* iface, int joints, std::span<std::int64_t> cycle_ns) {
  socketcan::SocketCanBus io;
  socketcan::OpenText text{};
  if (io.open(iface, hal::sim_socket_options(hal::SimSide::kController), &text) != socketcan::Status::kOk) {
    return std::string("open ") + iface + ": " + text.c_str();
  }
  const pid_t child = fork();
  if (child < 0) return "fork failed";
  if (child == 0) sim_echo(iface, joints, cycle_ns.size());
  hal::CanFrame torque{};
  torque.id = sp::kIdTorque;
  torque.len = sp::torque_len(joints);
  torque.flags = hal::can_flag::kFd;
  hal::CanFrame in{};
  std::string err;
  if (io.receive(in, io.now_ns() + 10 * kFrameDeadlineNs) != hal::BusResult::kOk) {
    err = "the echo process did not come up";
  }
  std::int64_t last = monotonic_ns();
  for (std::size_t i = 0; i < cycle_ns.size() && err.empty(); ++i) {
    const std::int64_t dl = io.now_ns() + kFrameDeadlineNs;
    if (io.send(torque, dl) != hal::BusResult::kOk || io.receive(in, dl) != hal::BusResult::kOk) {
      err = "round trip " + std::to_string(i) + " failed";
      break;
    }
    const std::int64_t now = monotonic_ns();
    cycle_ns[i] = now - last;
    last = now;
  }
  if (!err.empty()) kill(child, SIGKILL);
  int st = 0;
  waitpid(child, &st, 0);
  if (err.empty() && !(WIFEXITED(st) && WEXITSTATUS(st) == 0)) err = "the echo process failed";
  return err;
}

std::string cia402_floor(const char* iface, int drives, std::span<std::int64_t> cycle_ns,
                         bool batched, std::int64_t* echo_cpu_ns) {
  if (drives < 1 || drives > cia402::kMaxNodeId - 1) return "drive count out of range";
  if (batched && drives + 1 > socketcan::kMaxBatch) return "batched floor: more drives than a batch";
  socketcan::SocketCanBus master;
  socketcan::SocketCanBus echo;
  socketcan::OpenText text{};
  if (master.open(iface, cia402::socket_options(cia402::SocketSide::kMaster), &text) != socketcan::Status::kOk ||
      echo.open(iface, cia402::socket_options(cia402::SocketSide::kAll), &text) != socketcan::Status::kOk) {
    return std::string("open ") + iface + ": " + text.c_str();
  }
  // Both sockets are bound before the first frame: nothing to wait for.
  std::atomic<bool> echo_failed{false};
  std::atomic<std::int64_t> echo_cpu{0};
  std::thread responder([&] {
    const auto cpu_ns = [] {
      timespec ts{};
      clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
      return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
    };
    const std::int64_t cpu0 = cpu_ns();
    struct Done {
      std::atomic<std::int64_t>& out;
      std::int64_t cpu0;
      decltype(cpu_ns)& now;
      ~Done() { out.store(now() - cpu0); }
    } done{echo_cpu, cpu0, cpu_ns};
    hal::CanFrame in[socketcan::kMaxBatch]{};
    hal::CanFrame tpdo[cia402::kMaxNodeId]{};
    for (int d = 0; d < drives; ++d) {
      tpdo[d].len = 8;
      tpdo[d].id = cia402::cob::kTpdo1 + static_cast<std::uint32_t>(d + 1);
    }
    std::size_t syncs = 0;
    while (syncs < cycle_ns.size()) {
      const std::int64_t dl = echo.now_ns() + kFrameDeadlineNs;
      hal::BusResult r{};
      const int n = batched ? echo.receive_batch(in, socketcan::kMaxBatch, dl, r)
                            : (r = echo.receive(in[0], dl), r == hal::BusResult::kOk ? 1 : 0);
      if (n == 0 || (r != hal::BusResult::kOk && r != hal::BusResult::kTimeout)) {
        echo_failed.store(true);
        return;
      }
      for (int i = 0; i < n; ++i) {
        if (in[i].id != cia402::cob::kSync) continue;  // the RPDOs: read, nothing to do
        ++syncs;
        bool good = true;
        if (batched) {
          good = echo.send_batch(tpdo, drives, dl) == hal::BusResult::kOk;
        } else {
          for (int d = 0; d < drives && good; ++d) good = echo.send(tpdo[d], dl) == hal::BusResult::kOk;
        }
        if (!good) {
          echo_failed.store(true);
          return;
        }
      }
    }
  });
  // RPDOs then SYNC, in one array: the batched master sends it in one call.
  hal::CanFrame out[cia402::kMaxNodeId + 1]{};
  for (int d = 0; d < drives; ++d)
    out[d] = cia402::rpdo1(static_cast<std::uint8_t>(d + 1), 0x000F, 0);
  out[drives] = cia402::sync();
  hal::CanFrame in[cia402::kMaxNodeId]{};
  std::string err;
  std::int64_t last = monotonic_ns();
  for (std::size_t i = 0; i < cycle_ns.size(); ++i) {
    const std::int64_t dl = master.now_ns() + kFrameDeadlineNs;
    bool good = true;
    if (batched) {
      good = master.send_batch(out, drives + 1, dl) == hal::BusResult::kOk;
      for (int got = 0; got < drives && good;) {
        hal::BusResult r{};
        const int n = master.receive_batch(in + got, drives - got, dl, r);
        good = n > 0;
        got += n;
      }
    } else {
      for (int d = 0; d <= drives && good; ++d) good = master.send(out[d], dl) == hal::BusResult::kOk;
      for (int d = 0; d < drives && good; ++d) good = master.receive(in[0], dl) == hal::BusResult::kOk;
    }
    if (!good) {
      err = "cycle " + std::to_string(i) + " failed";
      break;
    }
    const std::int64_t now = monotonic_ns();
    cycle_ns[i] = now - last;
    last = now;
  }
  responder.join();  // ends after its last SYNC, or on its receive deadline
  if (echo_cpu_ns != nullptr) *echo_cpu_ns = echo_cpu.load();
  if (err.empty() && echo_failed.load()) err = "the echo thread failed";
  return err;
}

pid_t spawn_plant(const std::string& cli, const char* iface,
                  const std::vector<std::string>& extra) {
  std::vector<std::string> args = {cli, "plant", "--iface", iface, "--quiet"};
  args.insert(args.end(), extra.begin(), extra.end());
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = -1;
  if (posix_spawn(&pid, cli.c_str(), nullptr, nullptr, argv.data(), environ) != 0) return -1;
  return pid;
}

void stop_child(pid_t pid) {
  if (pid <= 0) return;
  kill(pid, SIGTERM);
  waitpid(pid, nullptr, 0);
}

}  // namespace aslpd::bench
