// The one CAN frame type: plain data, classic or FD, used by every CAN room (the CiA 402
// master, the sim backend and its protocol, the virtual plant and drives, the SocketCAN
// transport, the tools). OS-free: nothing here includes a Linux header, so protocol code
// and the virtual devices use it without linking a socket library.
//
// Costs: a CanFrame is 80 bytes, trivially copyable, never allocates; every function
// here is a few compares.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <type_traits>

namespace aslpd::hal {

// Largest payload of any frame we carry (CAN FD: 64 bytes; classic CAN: 8).
inline constexpr std::size_t kCanMaxPayload = 64;
inline constexpr std::size_t kCanClassicMaxPayload = 8;

// Frame flag bits (CanFrame::flags).
namespace can_flag {
inline constexpr std::uint8_t kExtended = 0x01;  // 29-bit identifier
inline constexpr std::uint8_t kRemote = 0x02;    // remote transmission request (classic only)
inline constexpr std::uint8_t kFd = 0x04;        // CAN FD frame (len up to 64)
inline constexpr std::uint8_t kBrs = 0x08;       // FD bit-rate switch
inline constexpr std::uint8_t kEsi = 0x10;       // FD error state indicator (sender error passive)
// Error frame from the driver (the identifier carries error class bits; SocketCAN's
// socketcan::decode_error() reads them). A CanBus never delivers one.
inline constexpr std::uint8_t kError = 0x20;
}  // namespace can_flag

// One classic or FD frame. Unused payload bytes are don't-care (zeroed on receive).
struct CanFrame {
  // Identifier without flag bits (11 or 29 bits); error class bits for kError.
  std::uint32_t id = 0;
  std::uint8_t len = 0;    // payload bytes: 0..8 classic, 0..8,12,16,20,24,32,48,64 FD
  std::uint8_t flags = 0;  // can_flag::* bits
  std::array<std::uint8_t, kCanMaxPayload> data{};
  // Receive time stamped by the kernel when the frame entered the socket layer,
  // CLOCK_REALTIME in ns (SO_TIMESTAMPNS). 0 when unknown (and on frames we build to send).
  std::int64_t rx_time_ns = 0;

  [[nodiscard]] constexpr bool is_fd() const noexcept { return (flags & can_flag::kFd) != 0; }
  [[nodiscard]] constexpr bool is_extended() const noexcept {
    return (flags & can_flag::kExtended) != 0;
  }
  [[nodiscard]] constexpr bool is_error() const noexcept { return (flags & can_flag::kError) != 0; }
};
static_assert(std::is_trivially_copyable_v<CanFrame>);
static_assert(sizeof(CanFrame) <= 80);

// True if `len` is a valid payload length for a classic (fd = false) or FD frame.
[[nodiscard]] constexpr bool valid_can_length(std::uint8_t len, bool fd) noexcept {
  if (len <= 8) return true;
  if (!fd) return false;
  return len == 12 || len == 16 || len == 20 || len == 24 || len == 32 || len == 48 || len == 64;
}

}  // namespace aslpd::hal
