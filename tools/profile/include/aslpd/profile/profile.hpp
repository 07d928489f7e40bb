// Learned profiles on disk: the feedforward torque of the last complete
// iteration, with what it was learned for, so hours of iterations survive a
// restart, a crash or a power cut. Format (little-endian, docs/config.md):
//
//   offset  size  field
//   0       8     magic "ASLPDPRF"
//   8       4     format_version (1)
//   12      4     header_bytes (kHeaderBytes)
//   16      ...   ProfileHeader fields, fixed slots (see encode_header)
//   H       8*S*N torque samples, tick-major (sample k of joint i at k*N + i), N m
//   end-8   4     CRC-32 (IEEE 802.3, reflected, as zlib) of every byte before it
//   end-4   4     end magic "PRF\n"
//
// Files: PATH (the newest), PATH.prev (the generation before it), PATH.tmp
// while writing. save_profile(): write PATH.tmp, fsync it, hard-link PATH to
// PATH.prev.tmp and rename that over PATH.prev, rename PATH.tmp over PATH,
// fsync the directory. At every instant PATH is a complete old or new
// profile and PATH.prev a complete older one.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "aslpd/types.hpp"

namespace aslpd::profile {

inline constexpr std::uint32_t kFormatVersion = 1;

struct ProfileHeader {
  std::uint32_t joints = 0;
  std::uint64_t samples = 0;      // ticks per iteration
  double rate_hz = 0.0;
  double duration_s = 0.0;        // samples / rate, kept for the message
  std::int64_t iteration = -1;    // the profile is T^iteration
  double kp0_Nm_per_rad[kMaxJoints]{};
  double kd0_Nm_s_per_rad[kMaxJoints]{};
  std::uint32_t schedule_kind = 0;  // aslpd::ScheduleKind
  double schedule_a = 0.0;
  double schedule_b = 0.0;
  double schedule_r = 0.0;
  double schedule_cap = 0.0;
  std::int32_t feedback_delay_ticks = 0;  // actuation delay the loop ran with
  std::uint32_t filter_kind = 0;          // 0: no feedback filter (none exists yet)
  std::uint32_t backend_kind = 0;         // aslpd::config::BackendKind
  std::uint64_t reference_hash = 0;
  std::uint64_t calibration_hash = 0;
};

inline constexpr std::size_t kHeaderBytes = 16 + 4 + 8 + 8 + 8 + 8 + 8 * kMaxJoints * 2 + 4 +
                                            8 * 4 + 4 + 4 + 4 + 8 + 8;
inline constexpr std::size_t kTrailerBytes = 8;

// Bytes of a whole file for `doubles` samples.
constexpr std::size_t file_bytes(std::size_t doubles) {
  return kHeaderBytes + 8 * doubles + kTrailerBytes;
}

std::uint32_t crc32(const unsigned char* data, std::size_t n, std::uint32_t crc = 0);

// Serialises into `out` (resized to file_bytes; no allocation if its capacity suffices).
void encode(const ProfileHeader& h, std::span<const double> samples, std::vector<unsigned char>& out);

enum class ReadStatus : std::uint8_t { kOk, kMissing, kCorrupt };
// Reads and checks size, magic, version and CRC. `why` says what failed.
ReadStatus read_profile_file(const std::string& path, ProfileHeader& h,
                             std::vector<double>& samples, std::string& why);

// The atomic save described above; false with `err` (errno text, step) on failure.
// `scratch` is the encode buffer (kept by the caller to avoid reallocating).
bool save_profile(const std::string& path, const ProfileHeader& h, std::span<const double> samples,
                  std::vector<unsigned char>& scratch, std::string& err);

std::string previous_path(const std::string& path);  // PATH.prev

// Whether a saved profile may be used for the run described by `expected`.
// Empty when it may; otherwise which field differs, file vs configuration.
// Gain and schedule differences are warnings (the profile is still a good
// first guess), appended to `warnings`.
std::string compare(const ProfileHeader& file, const ProfileHeader& expected,
                    bool allow_other_backend, std::vector<std::string>& warnings);

struct LoadOutcome {
  enum class Kind : std::uint8_t { kNone, kLoaded, kRefused } kind = Kind::kNone;
  bool from_previous = false;  // PATH was corrupt or missing; PATH.prev used
  std::string message;         // what happened, one line per event
  std::vector<std::string> warnings;
  ProfileHeader header{};
  std::vector<double> samples;
};

// PATH if it is intact, else PATH.prev; a profile that is intact but made for
// another run is refused (kRefused, message naming the field), not replaced
// by the older generation. kNone when neither file is usable.
LoadOutcome load_profile(const std::string& path, const ProfileHeader& expected,
                         bool allow_other_backend);

}  // namespace aslpd::profile
