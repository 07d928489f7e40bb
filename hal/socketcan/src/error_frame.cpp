#include "aslpd/socketcan/error_frame.hpp"

#include <linux/can.h>
#include <linux/can/error.h>

namespace aslpd::socketcan {

const char* to_string(BusState s) noexcept {
  switch (s) {
    case BusState::kErrorActive: return "error-active";
    case BusState::kErrorWarning: return "error-warning";
    case BusState::kErrorPassive: return "error-passive";
    case BusState::kBusOff: return "bus-off";
  }
  return "unknown";
}

ErrorInfo decode_error(const hal::CanFrame& frame) noexcept {
  ErrorInfo e{};
  if (!frame.is_error()) return e;
  const std::uint32_t c = frame.id;
  const auto& d = frame.data;
  e.tx_timeout = (c & CAN_ERR_TX_TIMEOUT) != 0;
  e.lost_arbitration = (c & CAN_ERR_LOSTARB) != 0;
  e.controller = (c & CAN_ERR_CRTL) != 0;
  e.protocol = (c & CAN_ERR_PROT) != 0;
  e.transceiver = (c & CAN_ERR_TRX) != 0;
  e.no_ack = (c & CAN_ERR_ACK) != 0;
  e.bus_off = (c & CAN_ERR_BUSOFF) != 0;
  e.bus_error = (c & CAN_ERR_BUSERROR) != 0;
  e.restarted = (c & CAN_ERR_RESTARTED) != 0;
  e.has_counters = (c & CAN_ERR_CNT) != 0;
  // Details are only meaningful when the class bit says so (drivers leave the rest 0).
  if (e.lost_arbitration) e.arbitration_bit = d[0];
  if (e.controller) e.controller_bits = d[1];
  if (e.protocol) {
    e.protocol_type = d[2];
    e.protocol_location = d[3];
  }
  if (e.transceiver) e.transceiver_status = d[4];
  if (e.has_counters) {
    e.tx_error_count = d[6];
    e.rx_error_count = d[7];
  }
  // The state the frame implies, most severe first. A restart brings the controller
  // back to error-active; CAN_ERR_CRTL_ACTIVE reports the same after passive/warning.
  if (e.bus_off) {
    e.implies_state = true;
    e.state = BusState::kBusOff;
  } else if (e.controller && (e.controller_bits & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) != 0) {
    e.implies_state = true;
    e.state = BusState::kErrorPassive;
  } else if (e.controller && (e.controller_bits & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) != 0) {
    e.implies_state = true;
    e.state = BusState::kErrorWarning;
  } else if (e.restarted || (e.controller && (e.controller_bits & CAN_ERR_CRTL_ACTIVE) != 0)) {
    e.implies_state = true;
    e.state = BusState::kErrorActive;
  }
  return e;
}

// Our ctrl:: bits are the kernel's; keep them so.
static_assert(ctrl::kRxOverflow == CAN_ERR_CRTL_RX_OVERFLOW && ctrl::kTxOverflow == CAN_ERR_CRTL_TX_OVERFLOW &&
              ctrl::kRxWarning == CAN_ERR_CRTL_RX_WARNING && ctrl::kTxWarning == CAN_ERR_CRTL_TX_WARNING &&
              ctrl::kRxPassive == CAN_ERR_CRTL_RX_PASSIVE && ctrl::kTxPassive == CAN_ERR_CRTL_TX_PASSIVE &&
              ctrl::kActive == CAN_ERR_CRTL_ACTIVE);
static_assert(hal::kCanMaxPayload == CANFD_MAX_DLEN && hal::kCanClassicMaxPayload == CAN_MAX_DLEN);

}  // namespace aslpd::socketcan
