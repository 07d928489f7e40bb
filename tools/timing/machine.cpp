#include "machine.hpp"

#include <sys/utsname.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>

namespace aslpd::timing {

std::string read_text(const std::string& path) {
  std::ifstream f(path);
  if (!f) return "";
  std::stringstream ss;
  ss << f.rdbuf();
  std::string s = ss.str();
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

std::string run_capture(const std::string& command) {
  FILE* p = popen(command.c_str(), "r");
  if (p == nullptr) return "";
  std::string out;
  char buf[512];
  while (std::fgets(buf, sizeof(buf), p) != nullptr) out += buf;
  pclose(p);
  while (!out.empty() && out.back() == '\n') out.pop_back();
  return out;
}

namespace {

std::string cpuinfo_field(const std::string& cpuinfo, const std::string& key) {
  std::istringstream in(cpuinfo);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind(key, 0) == 0) {
      const auto c = line.find(':');
      if (c != std::string::npos) return line.substr(c + 2);
    }
  }
  return "";
}

// What the kernel config built in: for a PREEMPT_DYNAMIC kernel that is only
// the default a boot parameter or debugfs can override.
std::string config_preempt(const std::string& release) {
  std::string cfg = run_capture("zcat /proc/config.gz 2>/dev/null | grep -E '^CONFIG_PREEMPT'");
  if (cfg.empty())
    cfg = run_capture("grep -E '^CONFIG_PREEMPT' /boot/config-" + release + " 2>/dev/null");
  if (cfg.empty()) return "";
  if (cfg.find("CONFIG_PREEMPT_RT=y") != std::string::npos) return "PREEMPT_RT";
  std::string model;
  if (cfg.find("CONFIG_PREEMPT_NONE=y") != std::string::npos) model = "none";
  if (cfg.find("CONFIG_PREEMPT_VOLUNTARY=y") != std::string::npos) model = "voluntary";
  if (cfg.find("CONFIG_PREEMPT=y") != std::string::npos) model = "full";
  if (cfg.find("CONFIG_PREEMPT_LAZY=y") != std::string::npos) model = "lazy";
  if (cfg.find("CONFIG_PREEMPT_DYNAMIC=y") != std::string::npos)
    model += " (PREEMPT_DYNAMIC build default)";
  return model;
}

std::string preemption(const std::string& release, std::string& evidence) {
  if (read_text("/sys/kernel/realtime") == "1") {
    evidence = "/sys/kernel/realtime = 1";
    return "PREEMPT_RT";
  }
  const std::string dbg = read_text("/sys/kernel/debug/sched/preempt");
  if (!dbg.empty()) {
    // e.g. "none voluntary (full) lazy": the active model is in parentheses.
    evidence = "/sys/kernel/debug/sched/preempt: " + dbg;
    const auto a = dbg.find('(');
    const auto b = dbg.find(')');
    if (a != std::string::npos && b != std::string::npos && b > a)
      return dbg.substr(a + 1, b - a - 1);
    return dbg;
  }
  const std::string cmdline = read_text("/proc/cmdline");
  const auto p = cmdline.find("preempt=");
  if (p != std::string::npos) {
    const std::string v = cmdline.substr(p + 8, cmdline.find(' ', p) - p - 8);
    evidence = "boot command line preempt=" + v;
    return v;
  }
  const std::string c = config_preempt(release);
  evidence =
      "no /sys/kernel/realtime, debugfs sched/preempt unreadable (not mounted?), no preempt= "
      "on the command line";
  if (!c.empty()) {
    evidence += "; kernel config says " + c;
    return c;
  }
  return "unknown";
}

std::string virtualisation(const std::string& cpuinfo) {
  std::string v;
  const std::string flags = cpuinfo_field(cpuinfo, "flags");
  const bool hyp = (" " + flags + " ").find(" hypervisor ") != std::string::npos;
  v = hyp ? "virtual machine (CPU 'hypervisor' flag set)" : "native (no 'hypervisor' CPU flag)";
  const std::string vendor = read_text("/sys/class/dmi/id/sys_vendor");
  const std::string product = read_text("/sys/class/dmi/id/product_name");
  if (!vendor.empty() || !product.empty()) v += "; DMI: " + vendor + " " + product;
  const std::string det = run_capture("systemd-detect-virt 2>/dev/null");
  if (!det.empty()) v += "; systemd-detect-virt: " + det;
  if (access("/.dockerenv", F_OK) == 0) v += "; in a container (/.dockerenv)";
  return v;
}

}  // namespace

std::vector<std::pair<std::string, std::string>> describe_machine() {
  std::vector<std::pair<std::string, std::string>> m;
  const std::string cpuinfo = read_text("/proc/cpuinfo");
  utsname u{};
  uname(&u);
  m.emplace_back("cpu_model", cpuinfo_field(cpuinfo, "model name"));
  m.emplace_back("cpus_online", std::to_string(sysconf(_SC_NPROCESSORS_ONLN)));
  m.emplace_back("kernel_release", u.release);
  m.emplace_back("kernel_version", u.version);
  std::string evidence;
  m.emplace_back("preemption_model", preemption(u.release, evidence));
  m.emplace_back("preemption_evidence", evidence);
  m.emplace_back("virtualisation", virtualisation(cpuinfo));
  m.emplace_back("clocksource",
                 read_text("/sys/devices/system/clocksource/clocksource0/current_clocksource"));
  m.emplace_back("sched_rt_runtime_us", read_text("/proc/sys/kernel/sched_rt_runtime_us"));
  m.emplace_back("sched_rt_period_us", read_text("/proc/sys/kernel/sched_rt_period_us"));
  m.emplace_back("isolated_cpus", read_text("/sys/devices/system/cpu/isolated"));
  m.emplace_back("nohz_full", read_text("/sys/devices/system/cpu/nohz_full"));
  m.emplace_back("cmdline", read_text("/proc/cmdline"));
  m.emplace_back("loadavg", read_text("/proc/loadavg"));
  return m;
}

}  // namespace aslpd::timing
