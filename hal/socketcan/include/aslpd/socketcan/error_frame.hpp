// The decoding of SocketCAN error frames (hal::CanFrame with can_flag::kError).
//
// Costs: decode_error() is a few bit tests on one frame (no syscalls, no memory).
// Only error_frame.cpp includes the kernel's <linux/can/error.h>; this header is OS-free,
// so tools can decode logged error frames without a socket.
#pragma once

#include <cstdint>

#include "aslpd/hal/can_frame.hpp"

namespace aslpd::socketcan {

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
[[nodiscard]] ErrorInfo decode_error(const hal::CanFrame& frame) noexcept;

}  // namespace aslpd::socketcan
