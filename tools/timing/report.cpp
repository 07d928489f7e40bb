#include "report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace aslpd::timing {

LatencySummary summarize(const telemetry::LatencyHistogram& h) {
  LatencySummary s{};
  s.count = h.count();
  s.overflow = h.overflow();
  s.min_ns = h.min_ns();
  s.p50_ns = h.quantile_ns(0.50);
  s.p99_ns = h.quantile_ns(0.99);
  s.p999_ns = h.quantile_ns(0.999);
  s.max_ns = h.max_ns();
  s.mean_ns = h.mean_ns();
  return s;
}

std::int64_t stat_ns(const LatencySummary& s, int i) {
  switch (i) {
    case 0:
      return s.p50_ns;
    case 1:
      return s.p99_ns;
    case 2:
      return s.p999_ns;
    default:
      return s.max_ns;
  }
}

Spread spread_of(std::vector<double> v) {
  Spread s{};
  s.n = static_cast<int>(v.size());
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  s.median = v.size() % 2 == 1 ? v[m] : 0.5 * (v[m - 1] + v[m]);
  s.min = v.front();
  s.max = v.back();
  return s;
}

namespace {
const WakeRun* find(const RateResult& r, const std::string& source, int repeat) {
  for (const WakeRun& w : r.runs) {
    if (w.source == source && w.repeat == repeat && w.error.empty()) return &w;
  }
  return nullptr;
}
}  // namespace

Spread stat_spread(const RateResult& r, const std::string& source, int stat) {
  std::vector<double> v;
  for (const WakeRun& w : r.runs) {
    if (w.source == source && w.error.empty())
      v.push_back(static_cast<double>(stat_ns(w.wake, stat)));
  }
  return spread_of(std::move(v));
}

Spread ratio_spread(const RateResult& r, const std::string& source, int stat) {
  std::vector<double> v;
  for (const WakeRun& w : r.runs) {
    if (w.source != source || !w.error.empty()) continue;
    const WakeRun* ct = find(r, "cyclictest", w.repeat);
    // A 0 us cyclictest percentile (a fast native machine) has no ratio.
    if (ct == nullptr || stat_ns(ct->wake, stat) <= 0) continue;
    v.push_back(static_cast<double>(stat_ns(w.wake, stat)) /
                static_cast<double>(stat_ns(ct->wake, stat)));
  }
  return spread_of(std::move(v));
}

namespace {

std::string us_cell(const Spread& s) {
  if (s.n == 0) return "-";
  char b[64];
  std::snprintf(b, sizeof(b), "%.0f [%.0f..%.0f]", s.median / 1e3, s.min / 1e3, s.max / 1e3);
  return b;
}
std::string ratio_cell(const Spread& s) {
  if (s.n == 0) return "-";
  char b[64];
  std::snprintf(b, sizeof(b), "%.2f [%.2f..%.2f]", s.median, s.min, s.max);
  return b;
}

}  // namespace

void print_table(const Report& rep) {
  std::printf("\n== Machine\n");
  for (const auto& [k, v] : rep.machine) std::printf("  %-22s %s\n", k.c_str(), v.c_str());
  for (const std::string& n : rep.notes) std::printf("  note: %s\n", n.c_str());

  if (!rep.compute.empty()) {
    std::printf(
        "\n== Compute: controller step (Google Benchmark, median of repetitions [min..max], ns)\n");
    std::printf("  %-7s %-24s %-24s %s\n", "joints", "ASL-PD", "plain PD", "ASL-PD / PD");
    for (const ComputeRow& a : rep.compute) {
      if (a.law != "ASL-PD") continue;
      for (const ComputeRow& p : rep.compute) {
        if (p.law != "plain PD" || p.joints != a.joints) continue;
        char ca[48];
        char cp[48];
        std::snprintf(ca, sizeof(ca), "%.1f [%.1f..%.1f]", a.median_ns, a.min_ns, a.max_ns);
        std::snprintf(cp, sizeof(cp), "%.1f [%.1f..%.1f]", p.median_ns, p.min_ns, p.max_ns);
        std::printf("  %-7d %-24s %-24s %.2f\n", a.joints, ca, cp, a.median_ns / p.median_ns);
      }
    }
  }

  const Settings& st = rep.settings;
  for (const RateResult& r : rep.wake) {
    char prio[16] = "";
    if (st.priority > 0) std::snprintf(prio, sizeof(prio), " %d", st.priority);
    char dma[24] = "untouched";
    if (st.dma_latency_us >= 0) std::snprintf(dma, sizeof(dma), "%d us", st.dma_latency_us);
    char cpu[16] = "any";
    if (st.cpu >= 0) std::snprintf(cpu, sizeof(cpu), "%d", st.cpu);
    std::printf(
        "\n== Wake latency at %.0f Hz: %.1f s x %d repeats, %s%s, cpu_dma_latency %s, cpu %s\n",
        r.rate_hz, st.duration_s, st.repeats, st.policy.c_str(), prio, dma, cpu);
    std::printf("   us: median over repeats [min..max]; ratio: ours / cyclictest per repeat\n");
    std::printf("  %-16s %-18s %-18s %-18s %-18s\n", "source", "p50", "p99", "p99.9", "max");
    for (const char* src : {"cyclictest", "idle", "full"}) {
      std::printf("  %-16s", src);
      for (int i = 0; i < kStats; ++i)
        std::printf(" %-18s", us_cell(stat_spread(r, src, i)).c_str());
      std::printf("\n");
    }
    for (const char* src : {"idle", "full"}) {
      std::printf("  %-16s", (std::string(src) + "/cyclictest").c_str());
      for (int i = 0; i < kStats; ++i)
        std::printf(" %-18s", ratio_cell(ratio_spread(r, src, i)).c_str());
      std::printf("\n");
    }
    std::printf(
        "  per run (ours): compute p50/p99 us, cycle p99 us, overruns, ring drops, loop-thread "
        "page faults minor/major during the run, duty\n");
    for (const WakeRun& w : r.runs) {
      if (!w.error.empty()) {
        std::printf("    %-5s r%d  FAILED: %s\n", w.source.c_str(), w.repeat, w.error.c_str());
        continue;
      }
      if (w.source == "cyclictest") continue;
      std::printf("    %-5s r%d  %6.2f/%6.2f  %7.2f  %3llu  %3llu  %lld/%lld  %.4f\n",
                  w.source.c_str(), w.repeat, static_cast<double>(w.compute.p50_ns) / 1e3,
                  static_cast<double>(w.compute.p99_ns) / 1e3,
                  static_cast<double>(w.cycle.p99_ns) / 1e3,
                  static_cast<unsigned long long>(w.overruns),
                  static_cast<unsigned long long>(w.ring_dropped),
                  static_cast<long long>(w.faults_after.minor - w.faults_before.minor),
                  static_cast<long long>(w.faults_after.major - w.faults_before.major), w.duty);
    }
  }

  print_can_table(rep.can);

  std::printf("\n== Suites\n");
  for (const SuiteStatus& s : rep.suites) {
    std::printf("  %-14s %-8s %s\n", s.name.c_str(), s.ran ? "ran" : "not run", s.note.c_str());
  }
}

std::string json_str(const std::string& s) {
  std::string o = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      o += '\\';
      o += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char b[8];
      std::snprintf(b, sizeof(b), "\\u%04x", c);
      o += b;
    } else {
      o += c;
    }
  }
  return o + "\"";
}

std::string json_num(double v) {
  if (!std::isfinite(v)) return "null";
  char b[40];
  std::snprintf(b, sizeof(b), "%.6g", v);
  return b;
}

namespace {

std::string esc(const std::string& s) {
  return json_str(s);
}
std::string num(double v) {
  return json_num(v);
}

std::string summary_json(const LatencySummary& s) {
  std::ostringstream o;
  o << "{\"count\":" << s.count << ",\"overflow\":" << s.overflow << ",\"min_ns\":" << s.min_ns
    << ",\"p50_ns\":" << s.p50_ns << ",\"p99_ns\":" << s.p99_ns << ",\"p99_9_ns\":" << s.p999_ns
    << ",\"max_ns\":" << s.max_ns << ",\"mean_ns\":" << num(s.mean_ns) << "}";
  return o.str();
}

std::string spread_json(const Spread& s) {
  return "{\"median\":" + num(s.median) + ",\"min\":" + num(s.min) + ",\"max\":" + num(s.max) +
         ",\"n\":" + std::to_string(s.n) + "}";
}

}  // namespace

bool write_json(const Report& rep, const std::string& path) {
  std::ostringstream o;
  o << "{\n\"machine\":{";
  for (std::size_t i = 0; i < rep.machine.size(); ++i) {
    o << (i ? "," : "") << "\n  " << esc(rep.machine[i].first) << ":" << esc(rep.machine[i].second);
  }
  const Settings& st = rep.settings;
  o << "},\n\"settings\":{\"duration_s\":" << num(st.duration_s) << ",\"repeats\":" << st.repeats
    << ",\"policy\":" << esc(st.policy) << ",\"priority\":" << st.priority << ",\"cpu\":" << st.cpu
    << ",\"dma_latency_us\":" << st.dma_latency_us << ",\"cyclictest\":" << esc(st.cyclictest)
    << ",\"cyclictest_version\":" << esc(st.cyclictest_version) << ",\"histogram_bin_ns\":1000},\n";
  o << "\"notes\":[";
  for (std::size_t i = 0; i < rep.notes.size(); ++i) o << (i ? "," : "") << esc(rep.notes[i]);
  o << "],\n\"rt_setup\":[";
  for (std::size_t i = 0; i < rep.rt_setup.size(); ++i) o << (i ? "," : "") << esc(rep.rt_setup[i]);
  o << "],\n\"compute\":[";
  for (std::size_t i = 0; i < rep.compute.size(); ++i) {
    const ComputeRow& c = rep.compute[i];
    o << (i ? "," : "") << "\n  {\"law\":" << esc(c.law) << ",\"joints\":" << c.joints
      << ",\"repetitions\":" << c.repetitions << ",\"median_ns\":" << num(c.median_ns)
      << ",\"min_ns\":" << num(c.min_ns) << ",\"max_ns\":" << num(c.max_ns) << "}";
  }
  o << "],\n\"wake\":[";
  for (std::size_t i = 0; i < rep.wake.size(); ++i) {
    const RateResult& r = rep.wake[i];
    o << (i ? "," : "") << "\n {\"rate_hz\":" << num(r.rate_hz) << ",\"summary\":{";
    bool first = true;
    for (const char* src : {"cyclictest", "idle", "full"}) {
      for (int s = 0; s < kStats; ++s) {
        o << (first ? "" : ",") << "\n   " << esc(std::string(src) + "_" + kStatNames[s] + "_ns")
          << ":" << spread_json(stat_spread(r, src, s));
        first = false;
        if (std::string(src) != "cyclictest") {
          o << ",\n   " << esc(std::string(src) + "_over_cyclictest_" + kStatNames[s]) << ":"
            << spread_json(ratio_spread(r, src, s));
        }
      }
    }
    o << "},\n  \"runs\":[";
    for (std::size_t j = 0; j < r.runs.size(); ++j) {
      const WakeRun& w = r.runs[j];
      o << (j ? "," : "") << "\n   {\"source\":" << esc(w.source) << ",\"repeat\":" << w.repeat
        << ",\"error\":" << esc(w.error) << ",\"wake\":" << summary_json(w.wake);
      if (w.source != "cyclictest") {
        o << ",\"compute\":" << summary_json(w.compute) << ",\"cycle\":" << summary_json(w.cycle)
          << ",\"overruns\":" << w.overruns << ",\"ring_dropped\":" << w.ring_dropped
          << ",\"records_written\":" << w.records_written
          << ",\"records_path\":" << esc(w.records_path)
          << ",\"page_faults_before\":{\"minor\":" << w.faults_before.minor
          << ",\"major\":" << w.faults_before.major
          << "},\"page_faults_after\":{\"minor\":" << w.faults_after.minor
          << ",\"major\":" << w.faults_after.major << "},\"duty\":" << num(w.duty);
      }
      o << "}";
    }
    o << "]}";
  }
  o << "],\n\"can\":" << can_json(rep.can) << ",\n\"suites\":[";
  for (std::size_t i = 0; i < rep.suites.size(); ++i) {
    const SuiteStatus& s = rep.suites[i];
    o << (i ? "," : "") << "\n  {\"name\":" << esc(s.name)
      << ",\"ran\":" << (s.ran ? "true" : "false") << ",\"note\":" << esc(s.note) << "}";
  }
  o << "]\n}\n";
  std::ofstream f(path);
  f << o.str();
  return static_cast<bool>(f);
}

std::string write_plot(const Report& rep, const std::string& dir) {
  if (std::system("command -v gnuplot >/dev/null 2>&1") != 0) {
    return "gnuplot not found: no plot (apt-get install gnuplot-nox; tools/install-deps.sh does)";
  }
  for (const RateResult& r : rep.wake) {
    // Bins summed over the repeats of each source: the shape, not one run.
    std::vector<std::vector<double>> cols(3);
    const char* srcs[3] = {"cyclictest", "idle", "full"};
    std::size_t nb = 0;
    std::int64_t xmax_ns = 0;
    for (std::size_t s = 0; s < 3; ++s) {
      for (const WakeRun& w : r.runs) {
        if (w.source != srcs[s] || !w.error.empty()) continue;
        if (cols[s].size() < w.wake_bins.size()) cols[s].resize(w.wake_bins.size(), 0.0);
        for (std::size_t i = 0; i < w.wake_bins.size(); ++i)
          cols[s][i] += static_cast<double>(w.wake_bins[i]);
        nb = std::max(nb, w.wake_bins.size());
        xmax_ns = std::max(xmax_ns, w.wake.max_ns);
      }
    }
    if (nb == 0) continue;
    const std::string stem =
        dir + "/wake_hist_" + std::to_string(static_cast<long long>(r.rate_hz)) + "hz";
    std::ofstream dat(stem + ".dat");
    dat << "# us cyclictest idle full (counts summed over repeats, 1 us bins)\n";
    const std::size_t last = std::min(nb, static_cast<std::size_t>(xmax_ns / 1000 + 2));
    for (std::size_t i = 0; i < last; ++i) {
      dat << i;
      for (std::size_t s = 0; s < 3; ++s) dat << ' ' << (i < cols[s].size() ? cols[s][i] : 0.0);
      dat << '\n';
    }
    dat.close();
    std::ofstream gp(stem + ".gp");
    gp << "set terminal png size 1000,600 noenhanced\nset output '" << stem << ".png'\n"
       << "set title 'Wake latency at " << r.rate_hz << " Hz (" << rep.settings.policy << ")'\n"
       << "set xlabel 'wake latency, us (1 us bins)'\nset ylabel 'cycles'\nset logscale y\n"
       << "set logscale x\nset xrange [1:" << (last + 1) << "]\nset yrange [0.8:*]\nset grid\n"
       << "plot '" << stem
       << ".dat' using ($1+0.5):($2>0?$2:1/0) with steps lw 2 title 'cyclictest', \\\n"
       << "  '' using ($1+0.5):($3>0?$3:1/0) with steps lw 2 title 'ours, idle', \\\n"
       << "  '' using ($1+0.5):($4>0?$4:1/0) with steps lw 2 title 'ours, full controller'\n";
    gp.close();
    const std::string cmd = "gnuplot '" + stem + ".gp' 2>" + stem + ".gp.log";
    if (std::system(cmd.c_str()) != 0) return "gnuplot failed (see " + stem + ".gp.log)";
    std::printf("plot: %s.png\n", stem.c_str());
  }
  return "";
}

}  // namespace aslpd::timing
