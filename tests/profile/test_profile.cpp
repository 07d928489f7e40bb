// Learned profiles: round trip, one load test per refusal reason, damaged
// files fall back to the previous generation, and the writer thread's
// hand-over neither blocks nor allocates on the calling (loop) thread.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "aslpd/profile/profile_writer.hpp"
#include "profile_fixture.hpp"

extern "C" void* __libc_malloc(std::size_t);
namespace {
thread_local bool t_counting = false;
std::atomic<long> g_allocs{0};
}  // namespace
extern "C" void* malloc(std::size_t n) {
  if (t_counting) g_allocs.fetch_add(1);
  return __libc_malloc(n);
}

namespace {

namespace fs = std::filesystem;
using namespace aslpd::profile;
using aslpd::profile::testing::consistent;
using aslpd::profile::testing::make_header;
using aslpd::profile::testing::make_samples;

// One directory per test: ctest runs the cases as parallel processes.
std::string fresh(const char* name) {
  std::string test = ::testing::UnitTest::GetInstance()->current_test_info()->name();
  for (char& c : test) c = (c == '/') ? '_' : c;
  const fs::path d = fs::path(::testing::TempDir()) / ("aslpd_profile_" + test);
  fs::create_directories(d);
  const std::string p = (d / name).string();
  for (const char* suffix : {"", ".prev", ".tmp", ".prev.tmp"}) fs::remove(p + suffix);
  return p;
}

void save(const std::string& path, std::int64_t g) {
  std::vector<unsigned char> scratch;
  std::string err;
  ASSERT_TRUE(save_profile(path, make_header(g), make_samples(g), scratch, err)) << err;
}

TEST(ProfileFile, RoundTripAndGenerations) {
  const std::string p = fresh("roundtrip.profile");
  save(p, 3);
  EXPECT_FALSE(fs::exists(previous_path(p)));
  save(p, 4);
  ProfileHeader h;
  std::vector<double> s;
  std::string why;
  ASSERT_EQ(read_profile_file(p, h, s, why), ReadStatus::kOk) << why;
  EXPECT_EQ(h.iteration, 4);
  EXPECT_TRUE(consistent(h, s));
  EXPECT_EQ(fs::file_size(p), file_bytes(40000));
  ASSERT_EQ(read_profile_file(previous_path(p), h, s, why), ReadStatus::kOk) << why;
  EXPECT_EQ(h.iteration, 3);  // the generation before is its own file
  EXPECT_FALSE(fs::exists(p + ".tmp"));
}

TEST(ProfileFile, Crc32KnownValue) {
  const unsigned char text[] = "123456789";
  EXPECT_EQ(crc32(text, 9), 0xCBF43926U);  // the standard check value
}

struct Refusal {
  const char* name;
  void (*change)(ProfileHeader&);
  const char* field;
};
// gtest prints the case by name, not as bytes.
void PrintTo(const Refusal& r, std::ostream* os) { *os << r.name; }

class LoadRefuses : public ::testing::TestWithParam<Refusal> {};

TEST_P(LoadRefuses, NamingTheField) {
  const std::string p = fresh("refuse.profile");  // per case: the name includes the parameter
  save(p, 5);
  ProfileHeader expected = make_header(0);
  GetParam().change(expected);
  const LoadOutcome o = load_profile(p, expected, false);
  EXPECT_EQ(o.kind, LoadOutcome::Kind::kRefused) << o.message;
  EXPECT_NE(o.message.find(GetParam().field), std::string::npos) << o.message;
  EXPECT_TRUE(o.samples.empty());
}

INSTANTIATE_TEST_SUITE_P(
    Reasons, LoadRefuses,
    ::testing::Values(Refusal{"joints", [](ProfileHeader& h) { h.joints = 3; }, "joints differs"},
                      Refusal{"rate", [](ProfileHeader& h) { h.rate_hz = 8000.0; }, "rate_hz differs"},
                      Refusal{"duration", [](ProfileHeader& h) { h.samples = 10000; h.duration_s = 2.5; },
                              "duration differs"},
                      Refusal{"reference", [](ProfileHeader& h) { h.reference_hash = 1; }, "reference differs"},
                      Refusal{"calibration", [](ProfileHeader& h) { h.calibration_hash = 1; },
                              "calibration differs"},
                      Refusal{"backend", [](ProfileHeader& h) { h.backend_kind = 2; },
                              "backend differs: the profile has in-process, the configuration cia402"}),
    [](const auto& p) { return std::string(p.param.name); });

TEST(ProfileLoad, OtherBackendOnlyWhenAllowed) {
  const std::string p = fresh("backend.profile");
  save(p, 5);
  ProfileHeader drives = make_header(0);
  drives.backend_kind = 2;
  drives.calibration_hash = 99;  // drives have their own calibration
  EXPECT_EQ(load_profile(p, drives, false).kind, LoadOutcome::Kind::kRefused);
  const LoadOutcome o = load_profile(p, drives, true);
  EXPECT_EQ(o.kind, LoadOutcome::Kind::kLoaded) << o.message;
  EXPECT_EQ(o.header.iteration, 5);
}

TEST(ProfileLoad, GainChangesAreWarningsNotRefusals) {
  const std::string p = fresh("gains.profile");
  save(p, 5);
  ProfileHeader e = make_header(0);
  e.kp0_Nm_per_rad[1] = 12.0;
  const LoadOutcome o = load_profile(p, e, false);
  EXPECT_EQ(o.kind, LoadOutcome::Kind::kLoaded) << o.message;
  ASSERT_EQ(o.warnings.size(), 1u);
  EXPECT_NE(o.warnings[0].find("joint 2"), std::string::npos);
}

TEST(ProfileLoad, CorruptedFileFallsBackToThePreviousGeneration) {
  const std::string p = fresh("corrupt.profile");
  save(p, 6);
  save(p, 7);
  {
    std::fstream f(p, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(kHeaderBytes + 1000));
    f.put('\x5a');  // one byte inside the torque samples
  }
  const LoadOutcome o = load_profile(p, make_header(0), false);
  EXPECT_EQ(o.kind, LoadOutcome::Kind::kLoaded) << o.message;
  EXPECT_TRUE(o.from_previous);
  EXPECT_EQ(o.header.iteration, 6);
  EXPECT_NE(o.message.find("CRC mismatch"), std::string::npos) << o.message;
  EXPECT_TRUE(consistent(o.header, o.samples));
}

TEST(ProfileLoad, TruncatedFileFallsBackToThePreviousGeneration) {
  const std::string p = fresh("truncated.profile");
  save(p, 8);
  save(p, 9);
  fs::resize_file(p, file_bytes(40000) - 100);
  const LoadOutcome o = load_profile(p, make_header(0), false);
  EXPECT_EQ(o.kind, LoadOutcome::Kind::kLoaded) << o.message;
  EXPECT_TRUE(o.from_previous);
  EXPECT_EQ(o.header.iteration, 8);
  EXPECT_NE(o.message.find("truncated"), std::string::npos) << o.message;
  fs::resize_file(p, 50);  // shorter than a header
  EXPECT_EQ(load_profile(p, make_header(0), false).header.iteration, 8);
}

TEST(ProfileLoad, BothGenerationsDamagedOrMissingStartsFresh) {
  const std::string p = fresh("both.profile");
  EXPECT_EQ(load_profile(p, make_header(0), false).kind, LoadOutcome::Kind::kNone);
  save(p, 1);
  save(p, 2);
  fs::resize_file(p, 400);
  fs::resize_file(previous_path(p), 400);
  const LoadOutcome o = load_profile(p, make_header(0), false);
  EXPECT_EQ(o.kind, LoadOutcome::Kind::kNone) << o.message;
  std::ofstream(p, std::ios::trunc) << "not a profile at all, but long enough to hold a header........"
                                    << std::string(400, 'x');
  ProfileHeader h;
  std::vector<double> s;
  std::string why;
  EXPECT_EQ(read_profile_file(p, h, s, why), ReadStatus::kCorrupt);
  EXPECT_NE(why.find("bad magic"), std::string::npos) << why;
}

TEST(ProfileWriter, SavesOffThreadWithoutAllocatingOnTheLoop) {
  const std::string p = fresh("writer.profile");
  ProfileWriter w;
  w.start(p, 40000);
  const std::vector<double> s = make_samples(11);
  const ProfileHeader h = make_header(11);
  t_counting = true;
  const bool accepted = w.submit(h, s);
  t_counting = false;
  EXPECT_TRUE(accepted);
  EXPECT_EQ(g_allocs.load(), 0) << "submit() allocated on the loop thread";
  w.flush();
  const WriterStats st = w.stats();
  EXPECT_EQ(st.saved, 1);
  EXPECT_EQ(st.failed, 0);
  EXPECT_EQ(st.last_saved_iteration, 11);
  std::printf("save latency %.2f ms, hand-over %.1f us\n", 1e-6 * static_cast<double>(st.max_save_ns),
              1e-3 * static_cast<double>(st.max_submit_ns));
  w.stop();
  const LoadOutcome o = load_profile(p, make_header(0), false);
  ASSERT_EQ(o.kind, LoadOutcome::Kind::kLoaded) << o.message;
  EXPECT_TRUE(consistent(o.header, o.samples));
}

TEST(ProfileWriter, BurstOfSubmitsNeverBlocksAndTheNewestWins) {
  const std::string p = fresh("burst.profile");
  ProfileWriter w;
  w.start(p, 40000);
  const std::vector<double> s = make_samples(0);
  for (int g = 0; g < 50; ++g) {
    std::vector<double> sg = make_samples(g);
    w.submit(make_header(g), sg);
  }
  w.stop();
  const WriterStats st = w.stats();
  EXPECT_EQ(st.submitted, 50);
  EXPECT_GE(st.saved, 1);
  EXPECT_EQ(st.failed, 0);
  // Accepted hand-overs either got saved or were replaced by a newer one;
  // skips are the ones refused while the writer was copying the slot.
  EXPECT_LE(st.saved + st.skipped, 50);
  const LoadOutcome o = load_profile(p, make_header(0), false);
  ASSERT_EQ(o.kind, LoadOutcome::Kind::kLoaded);
  EXPECT_TRUE(consistent(o.header, o.samples));
  EXPECT_EQ(o.header.iteration, st.last_saved_iteration);
}

}  // namespace
