// Names of the CANopen objects this master configures and reads, of NMT commands,
// CiA 402 controlword commands and the EMCY error register bits: one table for every
// reader of the bus (the `aslpd decode` tool today; fault messages can use it too).
// Names follow CiA 301 / CiA 402 (/work/shared/notes/can-protocols.md); 0x2F00 is the
// virtual plant's simulation object (sim/virtual_drives), not a standard one.
//
// Costs: header-only, constexpr switches over integers; returns static strings or
// nullptr; no allocation, no exceptions, no syscalls.
#pragma once

#include <cstdint>

namespace aslpd::cia402 {

// The object at `index` (nullptr when this table has no name for it).
[[nodiscard]] constexpr const char* object_name(std::uint16_t index) noexcept {
  if (index >= 0x1400 && index <= 0x1403) return "RPDO communication parameter";
  if (index >= 0x1600 && index <= 0x1603) return "RPDO mapping parameter";
  if (index >= 0x1800 && index <= 0x1803) return "TPDO communication parameter";
  if (index >= 0x1A00 && index <= 0x1A03) return "TPDO mapping parameter";
  switch (index) {
    case 0x1000:
      return "device type";
    case 0x1001:
      return "error register";
    case 0x1005:
      return "COB-ID SYNC";
    case 0x1006:
      return "communication cycle period";
    case 0x1016:
      return "consumer heartbeat time";
    case 0x1017:
      return "producer heartbeat time";
    case 0x1018:
      return "identity object";
    case 0x1019:
      return "synchronous counter overflow value";
    case 0x2F00:
      return "virtual plant simulation reset";
    case 0x603F:
      return "error code";
    case 0x6007:
      return "abort connection option code";
    case 0x6040:
      return "controlword";
    case 0x6041:
      return "statusword";
    case 0x605A:
      return "quick stop option code";
    case 0x6060:
      return "modes of operation";
    case 0x6061:
      return "modes of operation display";
    case 0x6064:
      return "position actual value";
    case 0x606C:
      return "velocity actual value";
    case 0x6071:
      return "target torque";
    case 0x6072:
      return "max torque";
    case 0x6076:
      return "motor rated torque";
    case 0x6077:
      return "torque actual value";
    case 0x6080:
      return "max motor speed";
    case 0x608F:
      return "position encoder resolution";
    case 0x6091:
      return "gear ratio";
    case 0x60C2:
      return "interpolation time period";
    case 0x60FE:
      return "digital outputs";
    case 0x6502:
      return "supported drive modes";
    default:
      return nullptr;
  }
}

// The sub-index of a record object (nullptr for sub 0 of a plain variable and for
// sub-indices this table has no name for).
[[nodiscard]] constexpr const char* subindex_name(std::uint16_t index, std::uint8_t sub) noexcept {
  const bool pdo_comm =
      (index >= 0x1400 && index <= 0x1403) || (index >= 0x1800 && index <= 0x1803);
  const bool pdo_map = (index >= 0x1600 && index <= 0x1603) || (index >= 0x1A00 && index <= 0x1A03);
  if (pdo_comm) {
    switch (sub) {
      case 0:
        return "highest sub-index";
      case 1:
        return "COB-ID";
      case 2:
        return "transmission type";
      case 3:
        return "inhibit time";
      case 5:
        return "event timer";
      case 6:
        return "SYNC start value";
      default:
        return nullptr;
    }
  }
  if (pdo_map) {
    if (sub == 0) return "number of mapped objects";
    constexpr const char* kEntry[] = {"mapped object 1", "mapped object 2", "mapped object 3",
                                      "mapped object 4", "mapped object 5", "mapped object 6",
                                      "mapped object 7", "mapped object 8"};
    return sub <= 8 ? kEntry[sub - 1] : nullptr;
  }
  switch (index) {
    case 0x1016:
      return sub == 0 ? "highest sub-index" : sub == 1 ? "consumer heartbeat time 1" : nullptr;
    case 0x1018:
      switch (sub) {
        case 0:
          return "highest sub-index";
        case 1:
          return "vendor-ID";
        case 2:
          return "product code";
        case 3:
          return "revision number";
        case 4:
          return "serial number";
        default:
          return nullptr;
      }
    case 0x2F00:
      switch (sub) {
        case 0:
          return "highest sub-index";
        case 1:
          return "initial position (REAL32 rad)";
        case 2:
          return "initial velocity (REAL32 rad/s)";
        case 3:
          return "reset (write 1)";
        default:
          return nullptr;
      }
    case 0x608F:
      switch (sub) {
        case 0:
          return "highest sub-index";
        case 1:
          return "encoder increments";
        case 2:
          return "motor revolutions";
        default:
          return nullptr;
      }
    case 0x6091:
      switch (sub) {
        case 0:
          return "highest sub-index";
        case 1:
          return "motor revolutions";
        case 2:
          return "shaft revolutions";
        default:
          return nullptr;
      }
    case 0x60C2:
      switch (sub) {
        case 0:
          return "highest sub-index";
        case 1:
          return "interpolation time period value";
        case 2:
          return "interpolation time index";
        default:
          return nullptr;
      }
    default:
      return nullptr;
  }
}

// NMT command specifier (0x000 byte 0) as text; nullptr when CiA 301 defines none.
[[nodiscard]] constexpr const char* nmt_command_name(std::uint8_t cs) noexcept {
  switch (cs) {
    case 0x01:
      return "start";
    case 0x02:
      return "stop";
    case 0x80:
      return "enter pre-operational";
    case 0x81:
      return "reset node";
    case 0x82:
      return "reset communication";
    default:
      return nullptr;
  }
}

// CiA 402 device control command a controlword 0x6040 encodes (bits 0-3 and 7;
// bits 4-6, 8 and up are mode-specific and ignored). Fault reset acts on the rising
// edge of bit 7, so a controlword with bit 7 set is named "fault reset".
[[nodiscard]] constexpr const char* controlword_command(std::uint16_t cw) noexcept {
  if ((cw & 0x0080u) != 0) return "fault reset";
  if ((cw & 0x0002u) == 0) return "disable voltage";
  if ((cw & 0x0006u) == 0x0002u) return "quick stop";
  if ((cw & 0x0007u) == 0x0006u) return "shutdown";
  if ((cw & 0x000Fu) == 0x0007u) return "switch on / disable operation";
  return "enable operation";  // (cw & 0x000F) == 0x000F
}

// Bit `bit` (0-7) of the error register 0x1001 (copied into every EMCY) as text.
[[nodiscard]] constexpr const char* error_register_bit_name(int bit) noexcept {
  constexpr const char* kBits[] = {"generic",       "current",
                                   "voltage",       "temperature",
                                   "communication", "device profile specific",
                                   "reserved",      "manufacturer specific"};
  return bit >= 0 && bit < 8 ? kBits[bit] : nullptr;
}

}  // namespace aslpd::cia402
