// The production loop's keys (issue 20): `realtime:` and task.max_overruns /
// task.stale_policy / task.stale_hold_max_ticks through the loader (good, bad type, out of
// range, unknown key, a key that does not apply), and tools/aslpd/production_loop.hpp: the
// real-drive rule against a fake sysfs tree, the defaults it resolves, the free-running
// refusal, and the real-time set-up's lines and strict refusal with scripted refusals.
#include <gtest/gtest.h>

#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "aslpd/config/config.hpp"
#include "production_loop.hpp"

namespace {

using aslpd::config::LoadResult;
namespace production = aslpd::production;
namespace fs = std::filesystem;

const char* const kBase =
    "format_version: 1\n"
    "backend: { kind: in-process, plant: serial-arm }\n"
    "joints: [ { name: a }, { name: b } ]\n"
    "controller:\n"
    "  kp0_Nm_per_rad: [20, 10]\n"
    "  kd0_Nm_s_per_rad: [20, 10]\n"
    "  schedule: { kind: paper }\n"
    "task:\n"
    "  reference: { kind: paper-serial }\n"
    "  rate_hz: 1000\n"
    "  iterations: 3\n";  // line 11; task keys appended from line 12

LoadResult load(const std::string& extra) {
  return aslpd::config::load_config_text(kBase + extra, "cfg.yaml", ::testing::TempDir());
}

std::string dump(const LoadResult& r) {
  std::string s;
  for (const auto& d : r.diagnostics) s += "  " + d.format() + "\n";
  return s;
}

// Exactly one error, at `key` on `line`, whose message contains `text`.
void expect_error(const std::string& extra, const std::string& key, int line,
                  const std::string& text) {
  const LoadResult r = load(extra);
  ASSERT_FALSE(r.ok()) << "accepted:\n" << extra;
  ASSERT_EQ(r.diagnostics.size(), 1u) << dump(r);
  EXPECT_EQ(r.diagnostics[0].key, key) << dump(r);
  EXPECT_EQ(r.diagnostics[0].line, line) << dump(r);
  EXPECT_NE(r.diagnostics[0].message.find(text), std::string::npos) << dump(r);
}

TEST(ConfigProduction, KeysReadAsWritten) {
  const LoadResult r = load(
      "  pacing: paced\n"
      "  max_overruns: 2\n"
      "  stale_policy: hold\n"
      "  stale_hold_max_ticks: 5\n"
      "realtime: { priority: 80, cpu: 1, lock_memory: true, dma_latency_us: 0, strict: true }\n");
  ASSERT_TRUE(r.ok()) << dump(r);
  const auto& t = r.config.task;
  EXPECT_EQ(t.pacing, aslpd::Pacing::kPaced);
  EXPECT_TRUE(t.max_overruns_given);
  EXPECT_EQ(t.max_overruns, 2);
  EXPECT_EQ(t.stale_policy, aslpd::StalePolicy::kHold);
  EXPECT_EQ(t.stale_hold_max_ticks, 5);
  const auto& rt = r.config.realtime;
  EXPECT_TRUE(rt.given);
  EXPECT_EQ(rt.priority, 80);
  EXPECT_EQ(rt.cpu, 1);
  EXPECT_TRUE(rt.lock_memory);
  EXPECT_EQ(rt.dma_latency_us, 0);
  EXPECT_TRUE(rt.strict);
}

TEST(ConfigProduction, DefaultsWhenAbsent) {
  const LoadResult r = load("");
  ASSERT_TRUE(r.ok()) << dump(r);
  EXPECT_FALSE(r.config.task.max_overruns_given);
  EXPECT_EQ(r.config.task.stale_policy, aslpd::StalePolicy::kStop);
  EXPECT_EQ(r.config.task.stale_hold_max_ticks, 3);
  EXPECT_FALSE(r.config.realtime.given);
  EXPECT_EQ(r.config.realtime.priority, 0);
  EXPECT_EQ(r.config.realtime.cpu, -1);
  EXPECT_EQ(r.config.realtime.dma_latency_us, -1);
  // -1 in a file: no limit, explicitly.
  const LoadResult u = load("  pacing: paced\n  max_overruns: -1\n");
  ASSERT_TRUE(u.ok()) << dump(u);
  EXPECT_EQ(u.config.task.max_overruns, -1);
}

TEST(ConfigProduction, BadTypesAreRefused) {
  expect_error("realtime: { priority: high }\n", "realtime.priority", 12, "integer");
  expect_error("realtime: { lock_memory: 3 }\n", "realtime.lock_memory", 12, "true or false");
  expect_error("realtime: { strict: maybe }\n", "realtime.strict", 12, "true or false");
  expect_error("realtime: [80, 1]\n", "realtime", 12, "map");
  expect_error("  pacing: paced\n  max_overruns: 1.5\n", "task.max_overruns", 13, "integer");
  expect_error("  stale_policy: keep\n", "task.stale_policy", 12, "stop");
}

TEST(ConfigProduction, OutOfRangeIsRefused) {
  expect_error("realtime: { priority: 100 }\n", "realtime.priority", 12, "99");
  expect_error("realtime: { priority: -1 }\n", "realtime.priority", 12, "0");
  expect_error("realtime: { cpu: 64 }\n", "realtime.cpu", 12, "63");
  expect_error("realtime: { cpu: -2 }\n", "realtime.cpu", 12, "-1");
  expect_error("realtime: { dma_latency_us: -5 }\n", "realtime.dma_latency_us", 12, "-1");
  expect_error("  pacing: paced\n  max_overruns: -2\n", "task.max_overruns", 13, "-1");
  expect_error("  stale_policy: hold\n  stale_hold_max_ticks: 0\n", "task.stale_hold_max_ticks",
               13, "1");
}

TEST(ConfigProduction, UnknownAndMisplacedKeysAreRefused) {
  expect_error("realtime: { priority: 10, affinity: 1 }\n", "realtime.affinity", 12, "unknown");
  expect_error("  max_overrun: 1\n", "task.max_overrun", 12, "unknown");
  // Overruns are counted only when paced; the hold limit only with the hold policy.
  expect_error("  max_overruns: 0\n", "task.max_overruns", 12, "paced");
  expect_error("  stale_hold_max_ticks: 2\n", "task.stale_hold_max_ticks", 12, "hold");
}

// A fake /sys/class/net: vcan0 (no device link), can0 (device -> a bus device whose driver
// is gs_usb), slcan0 (no device link, not named vcan).
class FakeSysfs : public ::testing::Test {
 protected:
  void SetUp() override {
    // One tree per test: ctest runs the tests of this file in parallel processes.
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    root_ = fs::path(::testing::TempDir()) / (std::string("aslpd_sysfs_") + info->name()) / "net";
    fs::remove_all(root_);
    fs::create_directories(root_ / "vcan0");
    std::ofstream(root_ / "vcan0" / "type") << "280\n";
    const fs::path dev = root_.parent_path() / "aslpd_sysfs_devices" / "1-1:1.0";
    fs::remove_all(dev.parent_path());
    fs::create_directories(dev);
    fs::create_directories(root_.parent_path() / "aslpd_sysfs_devices" / "drivers" / "gs_usb");
    fs::create_directory_symlink(root_.parent_path() / "aslpd_sysfs_devices" / "drivers" / "gs_usb",
                                 dev / "driver");
    fs::create_directories(root_ / "can0");
    std::ofstream(root_ / "can0" / "type") << "280\n";
    fs::create_directory_symlink(dev, root_ / "can0" / "device");
    fs::create_directories(root_ / "slcan0");
  }
  fs::path root_;
};

TEST_F(FakeSysfs, ADeviceLinkMeansRealDrivesAndVcanIsVirtual) {
  const auto vcan = production::classify_can_interface("vcan0", root_.string());
  EXPECT_TRUE(vcan.exists);
  EXPECT_TRUE(vcan.is_virtual) << vcan.why;
  EXPECT_FALSE(production::real_drives(aslpd::config::BackendKind::kCia402, vcan));

  const auto can = production::classify_can_interface("can0", root_.string());
  EXPECT_TRUE(can.exists);
  EXPECT_FALSE(can.is_virtual);
  EXPECT_EQ(can.why, "driver gs_usb");
  EXPECT_TRUE(production::real_drives(aslpd::config::BackendKind::kCia402, can));
  // Not cia402: never real drives (sim-can talks to a virtual plant).
  EXPECT_FALSE(production::real_drives(aslpd::config::BackendKind::kSimCan, can));

  const auto sl = production::classify_can_interface("slcan0", root_.string());
  EXPECT_FALSE(sl.is_virtual) << "no device link and not vcan*: the safe side is real";

  const auto none = production::classify_can_interface("can9", root_.string());
  EXPECT_FALSE(none.exists);
  EXPECT_FALSE(production::real_drives(aslpd::config::BackendKind::kCia402, none));
}

TEST_F(FakeSysfs, RealDrivesArePacedOnlyAndDefaultToNoOverrun) {
  const auto can = production::classify_can_interface("can0", root_.string());
  const std::string why =
      production::pacing_refusal(aslpd::Pacing::kFreeRunning, true, can, "can0", "task.pacing: paced");
  EXPECT_NE(why.find("task.pacing: paced"), std::string::npos) << why;
  EXPECT_NE(why.find("driver gs_usb"), std::string::npos) << why;
  EXPECT_EQ(production::pacing_refusal(aslpd::Pacing::kPaced, true, can, "can0", "x"), "");
  EXPECT_EQ(production::pacing_refusal(aslpd::Pacing::kFreeRunning, false, can, "vcan0", "x"), "");

  aslpd::config::TaskConfig t{};
  t.pacing = aslpd::Pacing::kPaced;
  EXPECT_EQ(production::resolve_max_overruns(t, true), 0);
  EXPECT_EQ(production::resolve_max_overruns(t, false), -1);
  t.max_overruns_given = true;
  t.max_overruns = 4;
  EXPECT_EQ(production::resolve_max_overruns(t, true), 4);
  const aslpd::ExecutiveConfig ec = production::executive_config(t, true);
  EXPECT_EQ(ec.max_overruns, 4);
  EXPECT_EQ(ec.stale_policy, aslpd::StalePolicy::kStop);
}

// RtOps that grants everything but SCHED_FIFO (EPERM), as an unprivileged user sees it.
class NoFifoOps final : public aslpd::hal::RtOps {
 public:
  int lock_all_memory() override { return 0; }
  int unlock_all_memory() override { return 0; }
  std::uint64_t memlock_limit_bytes() override { return UINT64_MAX; }
  int rtprio_limit() override { return 0; }
  int get_thread_sched(int& policy, int& priority) override {
    policy = 0;
    priority = 0;
    return 0;
  }
  int set_thread_sched(int, int) override { return EPERM; }
  int get_thread_affinity(std::uint64_t& mask) override {
    mask = 3;
    return 0;
  }
  int set_thread_affinity(std::uint64_t) override { return 0; }
  int open_dma_latency(std::int32_t, int& handle) override {
    handle = 7;
    return 0;
  }
  void close_dma_latency(int) override {}
};

std::string apply(const aslpd::config::RealtimeConfig& rt, bool real, std::string& lines) {
  NoFifoOps ops;
  aslpd::hal::RtSetup setup(ops);
  char buf[2048] = {};
  std::FILE* out = fmemopen(buf, sizeof buf - 1, "w");
  const std::string refused = production::apply_realtime(setup, production::rt_request(rt, real), out);
  std::fclose(out);
  lines = buf;
  return refused;
}

TEST(ProductionRealtime, OneLinePerStepAndStrictRefusesOnRealDrivesOnly) {
  aslpd::config::RealtimeConfig rt{};
  rt.given = true;
  rt.priority = 80;
  rt.cpu = 1;
  rt.lock_memory = true;
  rt.strict = true;
  std::string lines;
  // Not real drives: the denied step is printed, the run goes on.
  EXPECT_EQ(apply(rt, false, lines), "");
  EXPECT_NE(lines.find("realtime: mlockall applied"), std::string::npos) << lines;
  EXPECT_NE(lines.find("realtime: SCHED_FIFO not permitted: priority 80 needs CAP_SYS_NICE"),
            std::string::npos)
      << lines;
  EXPECT_NE(lines.find("(Operation not permitted)"), std::string::npos) << lines;
  EXPECT_NE(lines.find("realtime: CPU affinity applied: pinned to CPU 1"), std::string::npos)
      << lines;
  EXPECT_EQ(lines.find("cpu_dma_latency"), std::string::npos) << "not requested: no line";
  // Real drives under strict: refused, naming the step and why.
  const std::string refused = apply(rt, true, lines);
  EXPECT_NE(refused.find("realtime.strict on real drives: SCHED_FIFO not permitted"),
            std::string::npos)
      << refused;
  EXPECT_NE(refused.find("Operation not permitted"), std::string::npos) << refused;
  EXPECT_NE(lines.find("realtime: CPU affinity skipped"), std::string::npos) << lines;
  // Without strict, real drives run on with what was granted.
  rt.strict = false;
  EXPECT_EQ(apply(rt, true, lines), "");
}

TEST(ProductionRealtime, TheUncommittedMessageNamesTheKeptProfile) {
  aslpd::IterationReport r{};
  r.iteration = 4;
  r.overruns = 3;
  EXPECT_EQ(production::uncommitted_message(r, 0),
            "iteration 4: 3 overruns > max_overruns 0: not committed, the profile of iteration 3 "
            "is kept");
}

}  // namespace
