// Replays a fuzz target's seed corpus (tests/fuzz/corpus/<target>/) and its
// regression inputs (tests/fuzz/regressions/<target>/: inputs that once
// crashed it) through the same LLVMFuzzerTestOneInput, as a plain gtest in
// every build (g++, clang, the sanitizer presets). A crash aborts the binary:
// the last "replay:" line on stderr names the input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include "fuzz_common.hpp"

namespace {

namespace fs = std::filesystem;

std::vector<fs::path> inputs(const fs::path& dir) {
  std::vector<fs::path> out;
  if (!fs::is_directory(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.is_regular_file() && e.path().filename().string()[0] != '.') out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

int replay(const fs::path& dir) {
  int n = 0;
  for (const fs::path& p : inputs(dir)) {
    std::ifstream f(p, std::ios::binary);
    const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(f)),
                                          std::istreambuf_iterator<char>());
    std::fprintf(stderr, "replay: %s (%zu bytes)\n", p.c_str(), bytes.size());
    LLVMFuzzerTestOneInput(bytes.data(), bytes.size());
    ++n;
  }
  return n;
}

TEST(FuzzReplay, SeedCorpus) {
  const int n = replay(fs::path(ASLPD_FUZZ_DIR) / "corpus" / ASLPD_FUZZ_TARGET);
  EXPECT_GT(n, 0) << "no seed corpus for " << ASLPD_FUZZ_TARGET;
}

TEST(FuzzReplay, Regressions) {
  replay(fs::path(ASLPD_FUZZ_DIR) / "regressions" / ASLPD_FUZZ_TARGET);
}

}  // namespace
