// Reader of can-utils `candump -L` log files (the format canplayer replays):
//
//   (1700000000.123456) vcan0 123#DEADBEEF      classic frame, 3 hex digits: 11-bit id
//   (1700000000.123456) vcan0 12345678#00       8 hex digits: 29-bit (extended) id
//   (1700000000.123456) vcan0 123#R             remote frame (123#R4: with DLC 4)
//   (1700000000.123456) vcan0 123##1DEADBEEF    CAN FD: one hex digit of flags (1 BRS, 2 ESI,
//                                               4 FDF) then 0..64 bytes (a valid FD length)
//   (1700000000.123456) vcan0 20000004#00040000 error frame: CAN_ERR_FLAG (0x20000000) in
//                                               an 8-digit id, the error class below it
//   ... 123#1122334455667788_C                   classic 8 bytes with a raw DLC of 9..15
// An optional direction marker " T" / " R" after the frame (newer candump -x) is accepted.
// Hex digits in either case; '.' between data bytes is accepted (canplayer syntax).
//
// Every line is bounded (kMaxLineChars): a longer one is reported and skipped, never
// buffered whole. A malformed line is reported with its number, the column and what was
// wrong, then skipped; nothing is dropped without being counted (Counters).
//
// Cost: O(line length) per line, one std::string for the interface name per record;
// this is tool code, never on a tick path.
#pragma once

#include <cstddef>
#include <cstdint>
#include <istream>
#include <string>
#include <string_view>

#include "aslpd/hal/can_frame.hpp"

namespace aslpd::canlog {

// The longest line we read: a CAN FD frame of 64 bytes with a 15-character interface name
// and a 20-digit timestamp is ~185 characters.
inline constexpr std::size_t kMaxLineChars = 256;
inline constexpr std::size_t kMaxIfaceChars = 15;       // IFNAMSIZ - 1
inline constexpr std::uint32_t kErrFlag = 0x20000000u;  // CAN_ERR_FLAG in an 8-digit id
inline constexpr std::uint32_t kErrMask = 0x1FFFFFFFu;

struct Record {
  std::int64_t time_s = 0;    // timestamp, whole seconds (as candump wrote them)
  std::uint32_t time_ns = 0;  // fraction of the second, ns (candump writes us)
  std::string iface;          // e.g. "vcan0"
  hal::CanFrame frame{};  // id without flags; flags: kExtended, kRemote, kFd, kBrs, kEsi, kError
  std::uint8_t len8_dlc = 0;  // classic frames with 8 bytes: the raw DLC 9..15 when given, else 0
  char direction = '\0';      // 'T' (sent), 'R' (received) when the line says so
};

enum class LineError : std::uint8_t {
  kNone = 0,
  kTooLong,     // more than kMaxLineChars characters
  kTimestamp,   // "(seconds.fraction)" missing or malformed
  kIface,       // interface name missing or too long
  kIdentifier,  // not 3 or 8 hex digits, or out of range
  kSeparator,   // no '#' after the identifier
  kData,        // data bytes malformed (odd digit count, non-hex, too many)
  kLength,      // length not valid for the frame type (FD lengths, raw DLC)
  kFlags,       // FD flags digit malformed or unknown bits
  kRemote,      // remote frame malformed
  kTrailing,    // characters after the frame
};

struct ParseError {
  LineError code = LineError::kNone;
  std::size_t column = 0;  // 1-based column where the problem is
  std::string message;     // what was wrong, e.g. "identifier '1234': 3 hex digits (standard) ..."
};

// Parses one line (without its newline; a trailing '\r' is ignored). Returns false and fills
// `err` when the line is malformed; `out` is then unspecified.
[[nodiscard]] bool parse_line(std::string_view line, Record& out, ParseError& err);

// The frame part in candump syntax, e.g. "123#DEADBEEF", "12345678#R", "123##1AB",
// "20000004#0004000000000000": what parse_line reads, uppercase, no separators.
[[nodiscard]] std::string format_frame(const hal::CanFrame& f, std::uint8_t len8_dlc = 0);

struct Counters {
  std::uint64_t lines = 0;      // lines read (every one is a frame, malformed or blank)
  std::uint64_t frames = 0;     // well-formed frame lines
  std::uint64_t malformed = 0;  // reported and skipped
  std::uint64_t blank = 0;      // empty or whitespace-only lines (skipped, counted)
};

// Reads a log line by line. next() returns each well-formed record; each malformed line
// comes back once as kMalformed with `err.message` prefixed "<name>:<line>:<column>: ".
class Reader {
 public:
  enum class Result : std::uint8_t { kFrame, kMalformed, kEnd };
  Reader(std::istream& in, std::string name) : in_(in), name_(std::move(name)) {}
  Result next(Record& out, ParseError& err);
  const Counters& counters() const { return counters_; }
  std::uint64_t line_number() const { return counters_.lines; }

 private:
  std::istream& in_;
  std::string name_;
  Counters counters_{};
  char buf_[kMaxLineChars + 2]{};
};

}  // namespace aslpd::canlog
