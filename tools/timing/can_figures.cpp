// The CAN path's computed figures (no bus needed): the CiA 402 configuration
// the timing tool measures and its bus load (docs/timing.md).
#include <cmath>

#include "can_path.hpp"
#include "serial_study.hpp"

namespace aslpd::timing {

cia402::Cia402Config timing_cia402_config(int drives) {
  cia402::Cia402Config c = tools::paper_cia402_config();
  const cia402::DriveConfig d0 = c.drive[0];
  c.drives = drives;
  for (int i = 0; i < drives && i < cia402::kMaxDrives; ++i) {
    c.drive[i] = d0;
    c.drive[i].node_id = static_cast<std::uint8_t>(i + 1);
  }
  return c;
}

BusFigures cia402_bus_figures(const cia402::Cia402Config& cfg, double rate_hz) {
  // The HAL's own function with the arguments Cia402Hal::configure passes it.
  const cia402::BusLoad l = cia402::bus_load(cfg.drives, cfg.statusword_cyclic, 1.0 / rate_hz,
                                             cfg.bitrate_bps, cfg.master_heartbeat_period_s);
  BusFigures b{};
  b.drives = cfg.drives;
  b.statusword_cyclic = cfg.statusword_cyclic;
  b.bitrate_bps = cfg.bitrate_bps;
  b.bits_per_cycle = l.bits_per_cycle;
  b.cycle_bus_time_s = l.cycle_bus_time_s;
  b.max_rate_hz = l.max_rate_hz;
  b.rate_hz = rate_hz;
  b.load = l.load;
  return b;
}

double cia402_plant_rate_hz(const cia402::Cia402Config& cfg, double rate_hz) {
  double r = rate_hz;
  if (cia402_bus_figures(cfg, r).load <= cfg.max_bus_load) return r;
  r = std::floor(r / 50.0) * 50.0;
  while (r > 50.0 && cia402_bus_figures(cfg, r).load > cfg.max_bus_load) r -= 50.0;
  return r;
}

}  // namespace aslpd::timing
