// SdoClient: expedited SDO transfers (CiA 301), the master as client, bring-up only. One
// transfer in flight at a time: request, wait for the reply to that index:sub (the master
// heartbeat served and other frames dispatched meanwhile), retry after a timeout up to the
// drive's sdo_retries (never after an abort), then tell the server we gave up (abort
// 0x05040000). A late reply to an earlier attempt, or a reply for another object, is
// skipped while waiting. The last reply (an abort's code) stays readable for the callers
// that decide on it (absent, read-only, type refused: drive_checks.cpp, pdo_setup.cpp).
//
// Costs: per transfer at most (1 + sdo_retries) x (one request frame + sdo_timeout_s of
// waiting), plus one abort frame after the last timeout: blocking, bounded, never on the
// tick path. on_reply() (dispatch) is O(1). Memory: 48 bytes (x86-64). No heap, no exceptions.
#pragma once

#include <cstdint>

#include "aslpd/cia402/master/link.hpp"

namespace aslpd::cia402 {

class NmtSupervisor;

class SdoClient {
 public:
  SdoClient(Link& link, NmtSupervisor& nmt) noexcept : link_(link), nmt_(nmt) {}

  // index:sub of drive d; errors recorded in the fault (index, sub, abort code).
  Error write(int d, std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::uint8_t size);
  Error read(int d, std::uint16_t index, std::uint8_t sub, std::uint32_t& value);
  // The last reply parsed (on kSdoAbort: value is the abort code).
  const SdoReply& reply() const { return reply_; }

  // An SDO response frame from drive d (node), from dispatch. False: no transfer of d is
  // waiting (the caller counts it as unexpected).
  bool on_reply(int d, std::uint8_t node, const Frame& f);

 private:
  // The request/wait/retry loop behind write and read.
  Error transfer(int d, const Frame& req, std::uint16_t index, std::uint8_t sub, bool write);
  void send_abort(int d, std::uint16_t index, std::uint8_t sub);

  Link& link_;
  NmtSupervisor& nmt_;
  bool pending_ = false;
  int drive_ = -1;
  bool done_ = false;
  SdoReply reply_{};
  Parse parse_ = Parse::kOk;
};

}  // namespace aslpd::cia402
