// SIGKILL at random points of saves, many times: the file on disk is always a
// complete profile, the previous one or the new one, never a mix; the
// previous generation is complete too. A kill lands mid-save when PATH.tmp
// is left behind; the test counts those to show the window was hit.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <random>
#include <thread>

#include "profile_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using namespace aslpd::profile;
using aslpd::profile::testing::consistent;
using aslpd::profile::testing::make_header;
using aslpd::profile::testing::make_samples;

TEST(ProfileKill, FileIsAlwaysACompleteOldOrNewProfile) {
  const fs::path dir = fs::path(::testing::TempDir()) / "aslpd_profile_kill";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string path = (dir / "kill.profile").string();
  std::mt19937 rng(20240607);
  // A save takes ~1-15 ms (fsync): delays up to 40 ms land before, in and between saves.
  std::uniform_int_distribution<int> delay_us(0, 40000);
  constexpr std::uint64_t kSamples = 20000;  // the paper's 5 s at 4 kHz: 320 KB per file
  std::int64_t last_seen = -1;
  int kills = 0;
  int mid_save = 0;
  // 12 s as a rule; on a loaded machine the saver gets little CPU, so the run
  // is extended (up to 90 s) until the counts asserted below are reached.
  const auto t0 = std::chrono::steady_clock::now();
  const auto enough = [&] { return kills >= 100 && mid_save >= 10 && last_seen >= 10; };
  const auto more = [&] {
    const auto dt = std::chrono::steady_clock::now() - t0;
    return dt < std::chrono::seconds(12) || (!enough() && dt < std::chrono::seconds(90));
  };
  while (more() && (kills < 300 || !enough())) {
    // The child continues the sequence of generations from what is on disk.
    const std::int64_t start = last_seen + 1;
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      std::vector<unsigned char> scratch;
      std::string err;
      for (std::int64_t g = start;; ++g) {
        if (!save_profile(path, make_header(g, kSamples), make_samples(g, kSamples), scratch, err)) _exit(3);
      }
    }
    std::this_thread::sleep_for(std::chrono::microseconds(500 + delay_us(rng)));
    kill(pid, SIGKILL);
    int st = 0;
    waitpid(pid, &st, 0);
    ASSERT_TRUE(WIFSIGNALED(st)) << "the saver exited on its own: status " << st;
    ++kills;
    if (fs::exists(path + ".tmp")) ++mid_save;
    ProfileHeader h;
    std::vector<double> s;
    std::string why;
    const ReadStatus rs = read_profile_file(path, h, s, why);
    if (rs == ReadStatus::kMissing) {
      ASSERT_EQ(last_seen, -1) << "PATH vanished after it existed";
      continue;  // killed before the first save completed
    }
    ASSERT_EQ(rs, ReadStatus::kOk) << "kill " << kills << ": " << why;
    ASSERT_TRUE(consistent(h, s)) << "kill " << kills << ": samples of another generation inside";
    ASSERT_GE(h.iteration, last_seen) << "went back in time";
    if (fs::exists(previous_path(path))) {
      ProfileHeader hp;
      std::vector<double> sp;
      ASSERT_EQ(read_profile_file(previous_path(path), hp, sp, why), ReadStatus::kOk) << why;
      ASSERT_TRUE(consistent(hp, sp));
      ASSERT_LE(hp.iteration, h.iteration);
    }
    last_seen = h.iteration;
  }
  std::printf("kills %d, of which mid-save (PATH.tmp left) %d, generations reached %lld\n", kills,
              mid_save, static_cast<long long>(last_seen));
  EXPECT_GE(kills, 100);
  EXPECT_GE(mid_save, 10) << "the kills never hit a save in progress";
  EXPECT_GE(last_seen, 10);
}

}  // namespace
