// `aslpd plant`: the virtual plant process. Serves the sim protocol
// (docs/sim-protocol.md) on a CAN interface until SIGINT/SIGTERM, stepping the
// selected sim/ model exactly one period per torque command (lockstep), and
// logs what it rejected. Exit: 0 after a signal, 4 when the interface cannot
// be opened, 1 on an I/O error.
#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>
#include <memory>
#include <string>

#include "aslpd/hal/socket_frame_io.hpp"
#include "aslpd/sim/plant_server.hpp"
#include "commands.hpp"

namespace aslpd::cli {

namespace {

volatile std::sig_atomic_t g_stop = 0;
extern "C" void on_signal(int) { g_stop = 1; }

struct PlantArgs {
  std::string iface = "vcan0";
  std::string robot;  // empty: whatever the controller selects
  double disturbance = 0.0;
  bool pin_disturbance = false;
  bool quiet = false;
};

void log_counters(const sim::PlantServerCounters& c, const char* when) {
  std::fprintf(stderr,
               "aslpd plant: %s: %u ticks stepped, %u resets, %u holds; rejected: %u length, %u "
               "unknown, %u stale, %u joint count, %u before select/reset; %u selects refused, %u "
               "foreign\n",
               when, c.ticks_stepped, c.resets, c.holds, c.rejected_length, c.rejected_unknown,
               c.rejected_stale, c.rejected_joints, c.rejected_not_selected, c.selects_refused,
               c.foreign);
}

int run_plant(const PlantArgs& a) {
  hal::SocketFrameIo io;
  socketcan::OpenText text{};
  if (io.open(a.iface.c_str(), hal::SocketFrameIo::Side::kPlant, &text) != socketcan::Status::kOk) {
    std::fprintf(stderr, "aslpd plant: error: %s\n", text.c_str());
    return 4;
  }
  sim::PlantServer server;
  if (a.robot == "serial") server.pin_robot(simproto::Robot::kSerialArm);
  if (a.robot == "fivebar") server.pin_robot(simproto::Robot::kFiveBar);
  if (a.pin_disturbance) server.pin_disturbance(a.disturbance);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  if (!a.quiet) {
    std::fprintf(stderr, "aslpd plant: serving on %s (robot %s)\n", a.iface.c_str(),
                 a.robot.empty() ? "as selected" : a.robot.c_str());
  }
  simproto::Frame in{};
  simproto::Frame out[sim::PlantServer::kMaxReplies];
  std::uint32_t logged_rejects = 0;
  std::int64_t next_log_ns = io.now_ns() + 5'000'000'000;
  while (g_stop == 0) {
    // Wake at least every 100 ms to notice a signal.
    const hal::IoResult r = io.receive(in, io.now_ns() + 100'000'000);
    if (r == hal::IoResult::kError) {
      std::fprintf(stderr, "aslpd plant: error: receive failed on %s\n", a.iface.c_str());
      return 1;
    }
    if (r == hal::IoResult::kOk) {
      const std::uint32_t before = server.counters().rejected_total();
      const int n = server.handle(in, out);
      for (int i = 0; i < n; ++i) {
        if (io.send(out[i], io.now_ns() + 100'000'000) != hal::IoResult::kOk) {
          std::fprintf(stderr, "aslpd plant: error: send failed on %s\n", a.iface.c_str());
          return 1;
        }
      }
      // The first rejections one by one (what and why), then periodic totals.
      if (server.counters().rejected_total() != before && logged_rejects < 10 && !a.quiet) {
        ++logged_rejects;
        std::fprintf(stderr, "aslpd plant: rejected frame id 0x%03X len %u%s\n",
                     static_cast<unsigned>(in.id), static_cast<unsigned>(in.len),
                     logged_rejects == 10 ? " (further rejections: totals only)" : "");
      }
    }
    if (!a.quiet && io.now_ns() > next_log_ns) {
      next_log_ns = io.now_ns() + 5'000'000'000;
      if (server.counters().rejected_total() > 0) log_counters(server.counters(), "so far");
    }
  }
  log_counters(server.counters(), "stopped");
  return 0;
}

}  // namespace

void register_plant(CLI::App& app, Action& action) {
  CLI::App* plant = app.add_subcommand(
      "plant", "virtual plant process: serve the sim protocol on a CAN interface until a signal");
  auto a = std::make_shared<PlantArgs>();
  plant->add_option("--iface", a->iface, "CAN interface (e.g. vcan0)");
  plant->add_option("--robot", a->robot, "serve only this robot (default: as selected)")
      ->check(CLI::IsMember({"serial", "fivebar"}));
  auto* dist = plant->add_option("--disturbance", a->disturbance,
                                 "serve only this disturbance level a (default: as selected)");
  plant->add_flag("--quiet", a->quiet, "log only the final counters");
  plant->callback([&action, a, dist] {
    a->pin_disturbance = dist->count() > 0;
    action = [a] { return run_plant(*a); };
  });
}

}  // namespace aslpd::cli
