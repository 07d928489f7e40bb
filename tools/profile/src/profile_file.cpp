// Encoding, reading and the atomic save of learned-profile files.
#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "aslpd/profile/profile.hpp"

namespace aslpd::profile {

namespace {

constexpr char kMagic[8] = {'A', 'S', 'L', 'P', 'D', 'P', 'R', 'F'};
constexpr char kEndMagic[4] = {'P', 'R', 'F', '\n'};

// Fixed little-endian layout written field by field (x86-64 and the ARM
// targets we build for are little-endian; memcpy keeps it alignment-free).
class Writer {
 public:
  explicit Writer(unsigned char* p) : p_(p) {}
  template <class T>
  void put(const T& v) {
    std::memcpy(p_ + n_, &v, sizeof v);
    n_ += sizeof v;
  }
  void raw(const void* v, std::size_t n) {
    std::memcpy(p_ + n_, v, n);
    n_ += n;
  }
  std::size_t size() const { return n_; }

 private:
  unsigned char* p_;
  std::size_t n_ = 0;
};

class Reader {
 public:
  explicit Reader(const unsigned char* p) : p_(p) {}
  template <class T>
  void get(T& v) {
    std::memcpy(&v, p_ + n_, sizeof v);
    n_ += sizeof v;
  }
  std::size_t size() const { return n_; }

 private:
  const unsigned char* p_;
  std::size_t n_ = 0;
};

// One list of fields for both directions, so reader and writer cannot drift.
template <class F>
void each_field(ProfileHeader& h, F&& f) {
  f(h.joints);
  f(h.samples);
  f(h.rate_hz);
  f(h.duration_s);
  f(h.iteration);
  for (double& v : h.kp0_Nm_per_rad) f(v);
  for (double& v : h.kd0_Nm_s_per_rad) f(v);
  f(h.schedule_kind);
  f(h.schedule_a);
  f(h.schedule_b);
  f(h.schedule_r);
  f(h.schedule_cap);
  f(h.feedback_delay_ticks);
  f(h.filter_kind);
  f(h.backend_kind);
  f(h.reference_hash);
  f(h.calibration_hash);
}

std::string errno_text(const char* step, const std::string& path) {
  return std::string(step) + " " + path + ": " + std::strerror(errno);
}

bool write_all(int fd, const unsigned char* p, std::size_t n) {
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

}  // namespace

std::uint32_t crc32(const unsigned char* data, std::size_t n, std::uint32_t crc) {
  // Bitwise CRC-32 (polynomial 0xEDB88320): a profile is written once per
  // iteration off the loop thread, so a table buys nothing worth its code.
  crc = ~crc;
  for (std::size_t i = 0; i < n; ++i) {
    crc ^= data[i];
    for (int b = 0; b < 8; ++b) crc = (crc >> 1) ^ (0xEDB88320U & (0U - (crc & 1U)));
  }
  return ~crc;
}

void encode(const ProfileHeader& header, std::span<const double> samples,
            std::vector<unsigned char>& out) {
  out.resize(file_bytes(samples.size()));
  ProfileHeader h = header;
  Writer w(out.data());
  w.raw(kMagic, sizeof kMagic);
  w.put(kFormatVersion);
  w.put(static_cast<std::uint32_t>(kHeaderBytes));
  each_field(h, [&w](auto& v) { w.put(v); });
  w.raw(samples.data(), samples.size_bytes());
  const std::uint32_t crc = crc32(out.data(), w.size());
  w.put(crc);
  w.raw(kEndMagic, sizeof kEndMagic);
}

ReadStatus read_profile_file(const std::string& path, ProfileHeader& h,
                             std::vector<double>& samples, std::string& why) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    why = errno_text("cannot open", path);
    return errno == ENOENT ? ReadStatus::kMissing : ReadStatus::kCorrupt;
  }
  std::vector<unsigned char> buf;
  unsigned char chunk[65536];
  for (;;) {
    const ssize_t r = ::read(fd, chunk, sizeof chunk);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) break;
    buf.insert(buf.end(), chunk, chunk + r);
  }
  ::close(fd);
  if (buf.size() < kHeaderBytes + kTrailerBytes) {
    why = path + " is truncated (" + std::to_string(buf.size()) + " bytes, less than a header)";
    return ReadStatus::kCorrupt;
  }
  if (std::memcmp(buf.data(), kMagic, sizeof kMagic) != 0) {
    why = path + " is not a learned profile (bad magic)";
    return ReadStatus::kCorrupt;
  }
  Reader r(buf.data() + sizeof kMagic);
  std::uint32_t version = 0;
  std::uint32_t header_bytes = 0;
  r.get(version);
  r.get(header_bytes);
  if (version != kFormatVersion || header_bytes != kHeaderBytes) {
    why = path + ": format_version " + std::to_string(version) + " (this build reads " +
          std::to_string(kFormatVersion) + ")";
    return ReadStatus::kCorrupt;
  }
  each_field(h, [&r](auto& v) { r.get(v); });
  const std::size_t doubles = static_cast<std::size_t>(h.samples) * h.joints;
  if (h.joints == 0 || h.joints > kMaxJoints || h.samples > (std::uint64_t{1} << 32) ||
      buf.size() != file_bytes(doubles)) {
    why = path + " is truncated or has the wrong size (" + std::to_string(buf.size()) +
          " bytes, the header announces " + std::to_string(file_bytes(doubles)) + ")";
    return ReadStatus::kCorrupt;
  }
  const std::size_t body = buf.size() - kTrailerBytes;
  std::uint32_t stored = 0;
  std::memcpy(&stored, buf.data() + body, sizeof stored);
  if (crc32(buf.data(), body) != stored ||
      std::memcmp(buf.data() + body + 4, kEndMagic, sizeof kEndMagic) != 0) {
    why = path + " is corrupted (CRC mismatch)";
    return ReadStatus::kCorrupt;
  }
  samples.resize(doubles);
  // A profile of zero samples leaves data() null: memcpy(nullptr, ..., 0) is undefined
  // (found by fuzz_profile under UBSan).
  if (doubles > 0) std::memcpy(samples.data(), buf.data() + kHeaderBytes, doubles * sizeof(double));
  return ReadStatus::kOk;
}

std::string previous_path(const std::string& path) { return path + ".prev"; }

bool save_profile(const std::string& path, const ProfileHeader& h, std::span<const double> samples,
                  std::vector<unsigned char>& scratch, std::string& err) {
  encode(h, samples, scratch);
  const std::string tmp = path + ".tmp";
  const std::string prev = previous_path(path);
  const std::string prev_tmp = prev + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    err = errno_text("cannot create", tmp);
    return false;
  }
  // fsync before the rename: otherwise a power cut can leave PATH naming a
  // file whose blocks never reached the disk (the classic zero-length file).
  if (!write_all(fd, scratch.data(), scratch.size()) || ::fsync(fd) != 0) {
    err = errno_text("cannot write", tmp);
    ::close(fd);
    ::unlink(tmp.c_str());
    return false;
  }
  ::close(fd);
  // Keep the current generation as PATH.prev: a hard link, then a rename, so
  // PATH itself is never missing, not even for an instant.
  ::unlink(prev_tmp.c_str());
  if (::link(path.c_str(), prev_tmp.c_str()) == 0) {
    if (::rename(prev_tmp.c_str(), prev.c_str()) != 0) {
      err = errno_text("cannot rename to", prev);
      return false;
    }
  } else if (errno != ENOENT) {
    err = errno_text("cannot link", prev_tmp);
    return false;
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    err = errno_text("cannot rename to", path);
    return false;
  }
  // The renames live in the directory: fsync it so they survive a power cut.
  std::string dir = std::filesystem::path(path).parent_path().string();
  if (dir.empty()) dir = ".";
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd < 0 || ::fsync(dfd) != 0) {
    err = errno_text("cannot fsync directory", dir);
    if (dfd >= 0) ::close(dfd);
    return false;
  }
  ::close(dfd);
  return true;
}

}  // namespace aslpd::profile
