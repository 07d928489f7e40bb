// What socket.cpp, socket_rx.cpp and socket_batch.cpp share: the kernel's frame sizes
// and cmsg arithmetic. Private to hal/socketcan/src.
#pragma once

#include <cstddef>
#include <cstdint>

#include <linux/can.h>
#include <sys/socket.h>
#include <time.h>

namespace aslpd::socketcan::detail {

inline constexpr std::size_t kCanMtu = sizeof(can_frame);      // 16
inline constexpr std::size_t kCanFdMtu = sizeof(canfd_frame);  // 72
static_assert(kCanFdMtu <= 80, "Socket's frame buffers hold a canfd_frame");

// cmsg arithmetic without the libc macros (they use C casts, which -Wold-style-cast refuses).
constexpr std::size_t cmsg_align(std::size_t n) noexcept { return (n + sizeof(std::size_t) - 1) & ~(sizeof(std::size_t) - 1); }
constexpr std::size_t cmsg_space(std::size_t n) noexcept { return cmsg_align(sizeof(cmsghdr)) + cmsg_align(n); }
static_assert(cmsg_space(sizeof(timespec)) + cmsg_space(sizeof(std::uint32_t)) <= 128, "control buffer size");

inline timespec to_timespec(std::int64_t ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(ns % 1'000'000'000);
  return ts;
}

}  // namespace aslpd::socketcan::detail
