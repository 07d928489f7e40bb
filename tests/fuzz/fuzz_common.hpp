// Shared by the fuzz targets (tests/fuzz/fuzz_*.cpp): a byte reader over the
// fuzzer's input, a check that aborts (libFuzzer reports it as a crash, the
// replay tests as a failure), and the frame layout the frame-sequence targets
// read. Built with clang as libFuzzer targets and with any compiler as the
// replay tests (fuzz_replay_main.cpp), so nothing here is clang-only.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>

#include "aslpd/sim/sim_protocol.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

#define ASLPD_FUZZ_CHECK(cond)                                                        \
  do {                                                                                \
    if (!(cond)) {                                                                    \
      std::fprintf(stderr, "%s:%d: fuzz invariant failed: %s\n", __FILE__, __LINE__, \
                   #cond);                                                            \
      std::abort();                                                                   \
    }                                                                                 \
  } while (0)

namespace aslpd::fuzz {

// Consumes the input front to back; reads past the end give zeros and set done().
class Bytes {
 public:
  Bytes(const std::uint8_t* data, std::size_t size) : p_(data), n_(size) {}
  bool done() const { return i_ >= n_; }
  std::size_t left() const { return done() ? 0 : n_ - i_; }
  std::uint8_t u8() { return i_ < n_ ? p_[i_++] : (i_ = n_ + 1, std::uint8_t{0}); }
  std::uint32_t u32() {
    std::uint32_t v = 0;
    for (int k = 0; k < 4; ++k) v |= static_cast<std::uint32_t>(u8()) << (8 * k);
    return v;
  }

 private:
  const std::uint8_t* p_;
  std::size_t n_;
  std::size_t i_ = 0;
};

// One sim-protocol frame from the input: [u8 id offset][u8 len][min(len, 64) bytes].
// The id is kIdFirst + (b & 0x0F), or a foreign id when bit 7 is set; the length is
// taken as is (lengths above 64 are legal input: the decoders must refuse them).
inline hal::CanFrame read_frame(Bytes& in) {
  hal::CanFrame f{};
  const std::uint8_t id = in.u8();
  f.id = (id & 0x80u) != 0 ? 0x200u + (id & 0x7Fu) : simproto::kIdFirst + (id & 0x0Fu);
  f.len = in.u8();
  const std::size_t body = f.len < simproto::kMaxLen ? f.len : simproto::kMaxLen;
  for (std::size_t i = 0; i < body; ++i) f.data[i] = in.u8();
  return f;
}

// The inverse of read_frame, for the seed generator.
template <class Out>
void write_frame(const hal::CanFrame& f, Out& out) {
  const std::uint32_t off = f.id - simproto::kIdFirst;
  out.push_back(static_cast<std::uint8_t>(f.id >= simproto::kIdFirst && f.id <= simproto::kIdLast
                                              ? off
                                              : 0x80u | (f.id & 0x7Fu)));
  out.push_back(f.len);
  const std::size_t body = f.len < simproto::kMaxLen ? f.len : simproto::kMaxLen;
  for (std::size_t i = 0; i < body; ++i) out.push_back(f.data[i]);
}

}  // namespace aslpd::fuzz
