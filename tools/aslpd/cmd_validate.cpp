// `aslpd validate CONFIG`: every check `run` makes before anything moves,
// without running. Exit 0 valid, 1 the file cannot be read, 2 invalid.
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "aslpd/config/config.hpp"
#include "commands.hpp"
#include "production_loop.hpp"

namespace aslpd::cli {

namespace {

int validate(const std::string& path, bool quiet) {
  const config::LoadResult res = config::load_config(path);
  int errors = 0;
  for (const config::Diagnostic& d : res.diagnostics) {
    std::fprintf(stderr, "%s\n", d.format_cli().c_str());
    errors += d.warning ? 0 : 1;
  }
  if (res.io_error) return 1;
  if (errors > 0) {
    std::fprintf(stderr, "%s: %d error%s, nothing was run\n", path.c_str(), errors,
                 errors == 1 ? "" : "s");
    return 2;
  }
  const config::Config& c = res.config;
  // The run's refusal of free-running on real drives, decided against sysfs now (the file
  // alone cannot say what the interface is).
  if (c.backend.kind == config::BackendKind::kCia402) {
    const production::InterfaceClass iface =
        production::classify_can_interface(c.backend.bus.interface);
    if (const std::string why = production::pacing_refusal(
            c.task.pacing, production::real_drives(c.backend.kind, iface), iface,
            c.backend.bus.interface, "task.pacing: paced");
        !why.empty()) {
      std::fprintf(stderr, "%s: error: %s\n", path.c_str(), why.c_str());
      return 2;
    }
  }
  if (quiet) return 0;
  const double ticks = std::round(config::task_duration_s(res) * c.task.rate_hz);
  std::printf("%s: valid\n", path.c_str());
  std::printf(
      "  backend    %s%s%s\n", config::to_string(c.backend.kind),
      c.backend.kind == config::BackendKind::kCia402 ? "" : ", plant ",
      c.backend.kind == config::BackendKind::kCia402 ? "" : config::to_string(c.backend.plant));
  std::printf("  joints     %d\n", c.joint_count());
  std::printf("  reference  %s, %.0f ticks per iteration at %g Hz, %d iterations\n",
              config::to_string(c.task.reference), ticks, c.task.rate_hz, c.task.iterations);
  if (const double bits = config::bus_bits_per_cycle(c);
      bits > 0.0 && c.backend.bus.bitrate_bit_s > 0.0) {
    std::printf("  bus        %s: %.0f bits per cycle, %.1f %% of %.0f bit/s (max %.0f %%)\n",
                c.backend.bus.interface.c_str(), bits,
                100.0 * bits * c.task.rate_hz / c.backend.bus.bitrate_bit_s,
                c.backend.bus.bitrate_bit_s, 100.0 * c.backend.bus.max_load);
  }
  std::printf("  profile    %s\n",
              c.profile.path.empty() ? "not persisted" : c.profile.path.c_str());
  {
    // Between iterations, and who holds the brakes: what a real arm needs to hear.
    const config::BetweenIterationsConfig& b = c.task.between_iterations;
    int brakes = 0;
    for (const config::JointConfig& j : c.joints) brakes += j.brake_control ? 1 : 0;
    if (b.mode == config::BetweenIterations::kReturnMove) {
      std::printf(
          "  between    return move (run-up %g s, run-out %g s, %s, <= %g rad/s, settle %g s "
          "within %g rad, timeout %g s)\n",
          c.task.run_up_s, c.task.run_out_s,
          b.gravity_compensation ? "gravity compensated" : "learned hold", b.max_velocity_rad_s,
          b.settle_s, b.position_tolerance_rad, b.timeout_s);
    } else {
      std::printf("  between    reset of the %s\n", c.backend.kind == config::BackendKind::kCia402
                                                        ? "virtual drives (0x2F00)"
                                                        : "simulated plant");
    }
    // The holding torque of preload, safe stop and return move (task.gravity_model).
    std::printf("  gravity    %s\n", config::to_string(c.task.gravity_model));
    if (std::isfinite(c.controller.schedule.cap))
      std::printf("  beta cap   %g (controller.schedule.cap)\n", c.controller.schedule.cap);
    if (brakes > 0)
      std::printf("  brakes     %d drive(s) under the master's control (0x60FE)\n", brakes);
  }
  production::print_validate_lines(c, stdout);
  if (c.controller.robust.enabled) {
    const config::RobustConfig& r = c.controller.robust;
    std::printf("  robust     gain bound %s, Q-filter %s\n",
                r.gain_bound == config::GainBoundMode::kOff      ? "off"
                : r.gain_bound == config::GainBoundMode::kRefuse ? "refuse"
                                                                 : "cap",
                r.q_filter ? "on" : "off");
  }
  return 0;
}

}  // namespace

void register_validate(CLI::App& app, Action& action) {
  CLI::App* cmd = app.add_subcommand(
      "validate", "check a configuration file without running it (exit 0 valid, 2 invalid)");
  auto path = std::make_shared<std::string>();
  auto quiet = std::make_shared<bool>(false);
  cmd->add_option("CONFIG", *path, "YAML configuration file")->required();
  cmd->add_flag("-q,--quiet", *quiet, "print errors only");
  cmd->footer("Example:\n  aslpd validate examples/paper-serial.yaml");
  cmd->callback(
      [&action, path, quiet] { action = [path, quiet] { return validate(*path, *quiet); }; });
}

}  // namespace aslpd::cli
