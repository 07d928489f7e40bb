// Fuzz target: the learned-profile loader (tools/profile read_profile_file and
// load_profile) on arbitrary file contents. Each input is loaded twice: as is,
// and with its CRC and end magic repaired, so the fuzzer also reaches what
// lies behind the CRC check (size arithmetic, the header comparison). The
// file lives in a per-process scratch directory. Invariants: an intact file
// gives joints x samples doubles; a loaded profile is what compare() accepts.
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "aslpd/profile/profile.hpp"
#include "fuzz_common.hpp"

namespace {

namespace pf = aslpd::profile;

const std::string& scratch_path() {
  static const std::string path = [] {
    namespace fs = std::filesystem;
    const fs::path d = fs::temp_directory_path() / ("aslpd_fuzz_profile_" + std::to_string(::getpid()));
    fs::create_directories(d);
    return (d / "fuzz.profile").string();
  }();
  return path;
}

void write_file(const std::string& path, const std::uint8_t* data, std::size_t size) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
}

pf::ProfileHeader expected_header() {
  pf::ProfileHeader h{};
  h.joints = 2;
  h.samples = 64;
  h.rate_hz = 4000.0;
  h.duration_s = 64.0 / 4000.0;
  h.kp0_Nm_per_rad[0] = 20.0;
  h.kp0_Nm_per_rad[1] = 10.0;
  h.kd0_Nm_s_per_rad[0] = 20.0;
  h.kd0_Nm_s_per_rad[1] = 10.0;
  return h;
}

void load_once(const std::uint8_t* data, std::size_t size) {
  const std::string& path = scratch_path();
  write_file(path, data, size);
  pf::ProfileHeader h{};
  std::vector<double> samples;
  std::string why;
  if (pf::read_profile_file(path, h, samples, why) == pf::ReadStatus::kOk) {
    ASLPD_FUZZ_CHECK(h.joints >= 1 && h.joints <= aslpd::kMaxJoints);
    ASLPD_FUZZ_CHECK(samples.size() == h.samples * h.joints);
  }
  const pf::ProfileHeader want = expected_header();
  const pf::LoadOutcome o = pf::load_profile(path, want, (size & 1u) != 0);
  if (o.kind == pf::LoadOutcome::Kind::kLoaded) {
    std::vector<std::string> w;
    ASLPD_FUZZ_CHECK(pf::compare(o.header, want, (size & 1u) != 0, w).empty());
    ASLPD_FUZZ_CHECK(o.samples.size() == o.header.samples * o.header.joints);
  } else {
    ASLPD_FUZZ_CHECK(o.samples.empty());
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  load_once(data, size);
  if (size >= pf::kHeaderBytes + pf::kTrailerBytes) {
    std::vector<std::uint8_t> fixed(data, data + size);
    const std::size_t body = size - pf::kTrailerBytes;
    const std::uint32_t crc = pf::crc32(fixed.data(), body);
    std::memcpy(fixed.data() + body, &crc, sizeof crc);
    std::memcpy(fixed.data() + body + 4, "PRF\n", 4);
    load_once(fixed.data(), fixed.size());
  }
  return 0;
}
