// CAN frames as plain data, and the decoding of SocketCAN error frames.
//
// Costs: a Frame is 80 bytes, trivially copyable, never allocates. decode_error() is a
// few bit tests on one frame (no syscalls, no memory). Nothing here includes a Linux
// header, so protocol code can use Frame without depending on SocketCAN.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <type_traits>

namespace aslpd::socketcan {

// Largest payload of any frame we carry (CAN FD: 64 bytes; classic CAN: 8).
inline constexpr std::size_t kMaxPayload = 64;
inline constexpr std::size_t kClassicMaxPayload = 8;

// Frame flag bits (Frame::flags).
namespace flag {
inline constexpr std::uint8_t kExtended = 0x01;  // 29-bit identifier
inline constexpr std::uint8_t kRemote = 0x02;    // remote transmission request (classic only)
inline constexpr std::uint8_t kFd = 0x04;        // CAN FD frame (len up to 64)
inline constexpr std::uint8_t kBrs = 0x08;       // FD bit-rate switch
inline constexpr std::uint8_t kEsi = 0x10;       // FD error state indicator (sender error passive)
inline constexpr std::uint8_t kError = 0x20;     // error frame from the driver: decode with decode_error()
}  // namespace flag

// One classic or FD frame. Unused payload bytes are don't-care (zeroed on receive).
struct Frame {
  std::uint32_t id = 0;     // identifier without flag bits (11 or 29 bits); error class bits for kError
  std::uint8_t len = 0;     // payload bytes: 0..8 classic, 0..8,12,16,20,24,32,48,64 FD
  std::uint8_t flags = 0;   // flag::* bits
  std::array<std::uint8_t, kMaxPayload> data{};
  // Receive time stamped by the kernel when the frame entered the socket layer,
  // CLOCK_REALTIME in ns (SO_TIMESTAMPNS). 0 when unknown (and on frames we build to send).
  std::int64_t rx_time_ns = 0;

  [[nodiscard]] constexpr bool is_fd() const noexcept { return (flags & flag::kFd) != 0; }
  [[nodiscard]] constexpr bool is_extended() const noexcept { return (flags & flag::kExtended) != 0; }
  [[nodiscard]] constexpr bool is_error() const noexcept { return (flags & flag::kError) != 0; }
};
static_assert(std::is_trivially_copyable_v<Frame>);
static_assert(sizeof(Frame) <= 80);

// True if `len` is a valid payload length for a classic (fd = false) or FD frame.
[[nodiscard]] constexpr bool valid_length(std::uint8_t len, bool fd) noexcept {
  if (len <= 8) return true;
  if (!fd) return false;
  return len == 12 || len == 16 || len == 20 || len == 24 || len == 32 || len == 48 || len == 64;
}

// Bus state of the controller as error frames report it (ISO 11898-1 fault confinement).
enum class BusState : std::uint8_t {
  kErrorActive = 0,   // normal
  kErrorWarning = 1,  // an error counter reached 96
  kErrorPassive = 2,  // an error counter reached 128: the node may no longer signal errors actively
  kBusOff = 3,        // TX error counter reached 256: the controller is off the bus until restarted
};
[[nodiscard]] const char* to_string(BusState s) noexcept;

// Controller-problem bits (error frame data[1]), as our own bit set.
namespace ctrl {
inline constexpr std::uint8_t kRxOverflow = 0x01;
inline constexpr std::uint8_t kTxOverflow = 0x02;
inline constexpr std::uint8_t kRxWarning = 0x04;
inline constexpr std::uint8_t kTxWarning = 0x08;
inline constexpr std::uint8_t kRxPassive = 0x10;
inline constexpr std::uint8_t kTxPassive = 0x20;
inline constexpr std::uint8_t kActive = 0x40;  // recovered to error active
}  // namespace ctrl

// What one error frame says. The layout is the kernel's (<linux/can/error.h>): the
// class bits travel in the identifier, details in the 8 data bytes.
struct ErrorInfo {
  bool tx_timeout = false;        // CAN_ERR_TX_TIMEOUT
  bool lost_arbitration = false;  // CAN_ERR_LOSTARB, bit in arbitration_bit
  bool controller = false;        // CAN_ERR_CRTL, details in controller_bits (ctrl::*)
  bool protocol = false;          // CAN_ERR_PROT, details in protocol_type / protocol_location
  bool transceiver = false;       // CAN_ERR_TRX, details in transceiver_status
  bool no_ack = false;            // CAN_ERR_ACK: nobody acknowledged our frame (no other node, wiring)
  bool bus_off = false;           // CAN_ERR_BUSOFF
  bool bus_error = false;         // CAN_ERR_BUSERROR
  bool restarted = false;         // CAN_ERR_RESTARTED: controller restarted after bus-off
  bool has_counters = false;      // CAN_ERR_CNT: tx/rx_error_count are valid
  std::uint8_t arbitration_bit = 0;
  std::uint8_t controller_bits = 0;
  std::uint8_t protocol_type = 0;      // CAN_ERR_PROT_* (data[2])
  std::uint8_t protocol_location = 0;  // CAN_ERR_PROT_LOC_* (data[3])
  std::uint8_t transceiver_status = 0;
  std::uint8_t tx_error_count = 0;
  std::uint8_t rx_error_count = 0;
  // The bus state this frame implies, if it implies one (bus-off, passive, warning, active,
  // restarted); `implies_state` is false for frames that say nothing about the state.
  bool implies_state = false;
  BusState state = BusState::kErrorActive;
};

// Decodes an error frame (frame.is_error()); for any other frame returns a default ErrorInfo.
[[nodiscard]] ErrorInfo decode_error(const Frame& frame) noexcept;

}  // namespace aslpd::socketcan
