// The CAN path's figures: order statistics, spreads over repeats, the table
// and the JSON object (docs/timing.md says what each means).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "report.hpp"

namespace aslpd::timing {

CycleStats cycle_stats(std::vector<std::int64_t> v) {
  CycleStats s{};
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  const auto n = v.size();
  const auto rank = [&](double p) {
    const auto r = static_cast<std::size_t>(std::ceil(p * static_cast<double>(n)));
    return v[std::clamp<std::size_t>(r, 1, n) - 1];
  };
  s.cycles = n;
  s.p50_ns = rank(0.50);
  s.p99_ns = rank(0.99);
  s.max_ns = v.back();
  double sum = 0.0;
  for (const std::int64_t x : v) sum += static_cast<double>(x);
  s.mean_ns = sum / static_cast<double>(n);
  s.per_s = s.mean_ns > 0.0 ? 1e9 / s.mean_ns : 0.0;
  return s;
}

double can_stat_ns(const CycleStats& s, int i) {
  switch (i) {
    case 0:
      return static_cast<double>(s.p50_ns);
    case 1:
      return static_cast<double>(s.p99_ns);
    case 2:
      return static_cast<double>(s.max_ns);
    default:
      return s.mean_ns;
  }
}

Spread can_spread(const CanCase& c, bool ours, int stat) {
  std::vector<double> v;
  for (const CanRun& r : c.runs) {
    if (r.error.empty()) v.push_back(can_stat_ns(ours ? r.ours : r.floor, stat));
  }
  return spread_of(std::move(v));
}

Spread can_ratio_spread(const CanCase& c, int stat) {
  std::vector<double> v;
  for (const CanRun& r : c.runs) {
    const double f = can_stat_ns(r.floor, stat);
    if (r.error.empty() && f > 0.0) v.push_back(can_stat_ns(r.ours, stat) / f);
  }
  return spread_of(std::move(v));
}

namespace {

std::string cell(const Spread& s, double scale, int decimals) {
  if (s.n == 0) return "-";
  char b[80];
  std::snprintf(b, sizeof(b), "%.*f [%.*f..%.*f]", decimals, s.median * scale, decimals,
                s.min * scale, decimals, s.max * scale);
  return b;
}

std::string stats_json(const CycleStats& s) {
  std::ostringstream o;
  o << "{\"cycles\":" << s.cycles << ",\"p50_ns\":" << s.p50_ns << ",\"p99_ns\":" << s.p99_ns
    << ",\"max_ns\":" << s.max_ns << ",\"mean_ns\":" << json_num(s.mean_ns)
    << ",\"cycles_per_s\":" << json_num(s.per_s) << "}";
  return o.str();
}

std::string spread_json(const Spread& s) {
  return "{\"median\":" + json_num(s.median) + ",\"min\":" + json_num(s.min) +
         ",\"max\":" + json_num(s.max) + ",\"n\":" + std::to_string(s.n) + "}";
}

Spread per_s_spread(const CanCase& c, bool ours) {
  std::vector<double> v;
  for (const CanRun& r : c.runs) {
    if (r.error.empty()) v.push_back(ours ? r.ours.per_s : r.floor.per_s);
  }
  return spread_of(std::move(v));
}

std::string label(const CanCase& c) {
  char b[64];
  std::snprintf(b, sizeof(b), "%s %d %s", c.name.c_str(), c.drives,
                c.name == "lockstep" ? "joints" : "drives");
  return b;
}

}  // namespace

void print_can_table(const CanSection& can) {
  std::printf("\n== CAN path");
  if (!can.available) {
    std::printf(": %s\n", can.why.c_str());
  } else {
    std::printf(
        " over %s (%s): %d cycles x %d repeats, ours and the raw-socket floor interleaved\n",
        can.iface.c_str(),
        can.ran_in.empty()   ? "ran where started"
        : can.ran_in == "vm" ? "ran in VM"
                             : "native",
        can.cycles, can.repeats);
    std::printf(
        "   us per cycle: median over repeats [min..max]; ratio: ours / floor per repeat\n");
    std::printf("  %-24s %-22s %-22s %-22s %s\n", "case", "p50", "p99", "max", "cycles/s");
    for (const CanCase& c : can.cases) {
      for (int side = 0; side < 3; ++side) {
        const char* what = side == 0 ? "ours" : side == 1 ? "floor" : "ours/floor";
        char name[96];
        std::snprintf(name, sizeof(name), "%s  %s", side == 0 ? label(c).c_str() : "", what);
        std::printf("  %-24s", name);
        for (int i = 0; i < 3; ++i) {
          const std::string t = side == 2 ? cell(can_ratio_spread(c, i), 1.0, 2)
                                          : cell(can_spread(c, side == 0, i), 1e-3, 0);
          std::printf(" %-22s", t.c_str());
        }
        // cycles/s = 1e9 / mean; on the ratio line: the ratio of the means (floor/ours in
        // cycles/s).
        std::printf(" %s\n", side == 2 ? cell(can_ratio_spread(c, 3), 1.0, 2).c_str()
                                       : cell(per_s_spread(c, side == 0), 1.0, 0).c_str());
      }
      std::printf("  %-24s %s\n", "", c.frames.c_str());
      if (c.name != "lockstep") {
        // The peer's CPU per cycle, and the mean cycle without it: the master's side.
        std::vector<double> op, fp, om, fm, rr;
        for (const CanRun& r : c.runs) {
          if (!r.error.empty()) continue;
          op.push_back(r.ours_peer_cpu_ns);
          fp.push_back(r.floor_peer_cpu_ns);
          const double a = r.ours.mean_ns - r.ours_peer_cpu_ns;
          const double b = r.floor.mean_ns - r.floor_peer_cpu_ns;
          om.push_back(a);
          fm.push_back(b);
          if (b > 0.0) rr.push_back(a / b);
        }
        std::printf("  %-24s peer thread CPU per cycle (mean, us): drives %s, echo %s\n", "",
                    cell(spread_of(op), 1e-3, 0).c_str(), cell(spread_of(fp), 1e-3, 0).c_str());
        std::printf("  %-24s mean cycle minus it (us): ours %s, floor %s, ours/floor %s\n", "",
                    cell(spread_of(om), 1e-3, 0).c_str(), cell(spread_of(fm), 1e-3, 0).c_str(),
                    cell(spread_of(rr), 1.0, 2).c_str());
      }
      for (const CanRun& r : c.runs) {
        if (!r.error.empty()) std::printf("    r%d FAILED: %s\n", r.repeat, r.error.c_str());
      }
    }
  }
  if (!can.sync_wire.empty()) {
    std::printf(
        "\n== SYNC on the wire vs the loop's wake, paced CiA 402 runs (same run, same deadlines; "
        "us)\n   wake = wake - deadline; wire = SYNC's kernel stamp (SyncWireTap) - deadline\n");
    std::printf("  %-26s %-8s %-22s %-22s %s\n", "case", "rate Hz", "wake p50/p99/max",
                "wire p50/p99/max", "syncs/ticks, overruns");
    for (const SyncWireRun& w : can.sync_wire) {
      char name[64];
      std::snprintf(name, sizeof(name), "%s %d drives r%d", w.batched ? "cia402-batch" : "cia402",
                    w.drives, w.repeat);
      char wake[64];
      char wire[64];
      std::snprintf(wake, sizeof(wake), "%.0f/%.0f/%.0f", static_cast<double>(w.wake.p50_ns) / 1e3,
                    static_cast<double>(w.wake.p99_ns) / 1e3, static_cast<double>(w.wake.max_ns) / 1e3);
      std::snprintf(wire, sizeof(wire), "%.0f/%.0f/%.0f", static_cast<double>(w.wire.p50_ns) / 1e3,
                    static_cast<double>(w.wire.p99_ns) / 1e3, static_cast<double>(w.wire.max_ns) / 1e3);
      std::printf("  %-26s %-8.0f %-22s %-22s %llu/%llu, %llu%s%s\n", name, w.rate_hz, wake, wire,
                  static_cast<unsigned long long>(w.syncs), static_cast<unsigned long long>(w.ticks),
                  static_cast<unsigned long long>(w.overruns), w.error.empty() ? "" : "  FAILED: ",
                  w.error.c_str());
      if (w.negative != 0 || w.tap_dropped != 0 || w.rx_dropped != 0) {
        std::printf("    %llu SYNCs before their deadline, tap dropped %llu, master rx_dropped +%llu\n",
                    static_cast<unsigned long long>(w.negative),
                    static_cast<unsigned long long>(w.tap_dropped),
                    static_cast<unsigned long long>(w.rx_dropped));
      }
    }
  }
  bool header = false;
  for (const CanCase& c : can.cases) {
    if (!c.has_bus) continue;
    if (c.name == "cia402-batch") continue;  // the same layout as "cia402"
    const BusFigures& b = c.bus;
    if (!header) {
      std::printf(
          "\n== CiA 402 bus load, classic CAN at %.0f kbit/s, 11-bit ids, worst-case stuffing "
          "(computed)\n",
          b.bitrate_bps / 1e3);
      std::printf("  %-7s %-11s %-12s %-14s %s\n", "drives", "bits/cycle", "bus time us",
                  "max rate Hz", "load (heartbeats incl.)");
      header = true;
    }
    std::printf("  %-7d %-11d %-12.1f %-14.1f %.1f %% at %.0f Hz%s\n", b.drives, b.bits_per_cycle,
                b.cycle_bus_time_s * 1e6, b.max_rate_hz, 100.0 * b.load, b.rate_hz,
                b.load > 1.0 ? " (does not fit)" : "");
  }
}

std::string can_json(const CanSection& can) {
  std::ostringstream o;
  o << "{\"available\":" << (can.available ? "true" : "false") << ",\"why\":" << json_str(can.why)
    << ",\"iface\":" << json_str(can.iface) << ",\"ran_in\":" << json_str(can.ran_in)
    << ",\"ran_in_vm\":" << (can.ran_in == "vm" ? "true" : "false") << ",\"cycles\":" << can.cycles
    << ",\"repeats\":" << can.repeats << ",\n \"cases\":[";
  for (std::size_t i = 0; i < can.cases.size(); ++i) {
    const CanCase& c = can.cases[i];
    o << (i ? "," : "") << "\n  {\"name\":" << json_str(c.name) << ",\"drives\":" << c.drives
      << ",\"frames\":" << json_str(c.frames) << ",\"plant_rate_hz\":" << json_num(c.plant_rate_hz);
    if (c.has_bus) {
      const BusFigures& b = c.bus;
      o << ",\"bus\":{\"bitrate_bps\":" << json_num(b.bitrate_bps)
        << ",\"statusword_cyclic\":" << (b.statusword_cyclic ? "true" : "false")
        << ",\"bits_per_cycle\":" << b.bits_per_cycle
        << ",\"cycle_bus_time_s\":" << json_num(b.cycle_bus_time_s)
        << ",\"max_rate_hz\":" << json_num(b.max_rate_hz) << ",\"rate_hz\":" << json_num(b.rate_hz)
        << ",\"load\":" << json_num(b.load) << "}";
    }
    o << ",\"summary\":{";
    for (int s = 0; s < kCanStats; ++s) {
      const std::string n = kCanStatNames[s];
      o << (s ? "," : "") << "\n   \"ours_" << n << "_ns\":" << spread_json(can_spread(c, true, s))
        << ",\"floor_" << n << "_ns\":" << spread_json(can_spread(c, false, s))
        << ",\"ours_over_floor_" << n << "\":" << spread_json(can_ratio_spread(c, s));
    }
    o << "},\n   \"runs\":[";
    for (std::size_t j = 0; j < c.runs.size(); ++j) {
      const CanRun& r = c.runs[j];
      o << (j ? "," : "") << "\n    {\"repeat\":" << r.repeat << ",\"error\":" << json_str(r.error)
        << ",\"ours\":" << stats_json(r.ours) << ",\"floor\":" << stats_json(r.floor)
        << ",\"ours_peer_cpu_ns\":" << json_num(r.ours_peer_cpu_ns)
        << ",\"floor_peer_cpu_ns\":" << json_num(r.floor_peer_cpu_ns) << "}";
    }
    o << "]}";
  }
  o << "],\n \"sync_wire\":[";
  const auto triple = [](const LatencyTriple& t) {
    return "{\"p50_ns\":" + std::to_string(t.p50_ns) + ",\"p99_ns\":" + std::to_string(t.p99_ns) +
           ",\"max_ns\":" + std::to_string(t.max_ns) + "}";
  };
  for (std::size_t i = 0; i < can.sync_wire.size(); ++i) {
    const SyncWireRun& w = can.sync_wire[i];
    o << (i ? "," : "") << "\n  {\"drives\":" << w.drives << ",\"rate_hz\":" << json_num(w.rate_hz)
      << ",\"batched\":" << (w.batched ? "true" : "false") << ",\"repeat\":" << w.repeat
      << ",\"error\":" << json_str(w.error) << ",\"wake\":" << triple(w.wake)
      << ",\"wire\":" << triple(w.wire) << ",\"ticks\":" << w.ticks << ",\"syncs\":" << w.syncs
      << ",\"negative\":" << w.negative << ",\"tap_dropped\":" << w.tap_dropped
      << ",\"rx_dropped\":" << w.rx_dropped << ",\"overruns\":" << w.overruns << "}";
  }
  o << "]}";
  return o.str();
}

}  // namespace aslpd::timing
