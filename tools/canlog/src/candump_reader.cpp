#include "aslpd/canlog/candump_reader.hpp"

#include <limits>

namespace aslpd::canlog {

namespace {

namespace flag = hal::can_flag;

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}
bool is_space(char c) {
  return c == ' ' || c == '\t';
}

// Shows a piece of the line in a message, bounded and with control bytes escaped.
std::string quote(std::string_view s) {
  std::string out = "'";
  const std::size_t n = s.size() < 24 ? s.size() : 24;
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c >= 0x20 && c < 0x7F) {
      out += static_cast<char>(c);
    } else {
      static const char* const kHex = "0123456789ABCDEF";
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 0x0F];
    }
  }
  if (n < s.size()) out += "...";
  return out + "'";
}

class Cursor {
 public:
  explicit Cursor(std::string_view s) : s_(s) {}
  bool end() const { return i_ >= s_.size(); }
  char peek() const { return end() ? '\0' : s_[i_]; }
  char take() { return end() ? '\0' : s_[i_++]; }
  std::size_t pos() const { return i_; }
  std::size_t column() const { return i_ + 1; }
  void skip_spaces() {
    while (!end() && is_space(s_[i_])) ++i_;
  }
  std::string_view rest() const { return end() ? std::string_view{} : s_.substr(i_); }
  // Characters up to the next space or the end.
  std::string_view token() const {
    std::size_t j = i_;
    while (j < s_.size() && !is_space(s_[j])) ++j;
    return s_.substr(i_, j - i_);
  }

 private:
  std::string_view s_;
  std::size_t i_ = 0;
};

bool fail(ParseError& err, LineError code, std::size_t column, std::string message) {
  err.code = code;
  err.column = column;
  err.message = std::move(message);
  return false;
}

bool parse_timestamp(Cursor& c, Record& out, ParseError& err) {
  const std::size_t col = c.column();
  if (c.take() != '(') {
    return fail(err, LineError::kTimestamp, col,
                "expected '(' and a timestamp like (1700000000.123456)");
  }
  // Seconds: at most 10 digits and below 2^63 ns, so seconds * 1e9 + ns never overflows.
  constexpr std::int64_t kMaxSeconds = std::numeric_limits<std::int64_t>::max() / 1'000'000'000 - 1;
  std::int64_t sec = 0;
  int digits = 0;
  while (c.peek() >= '0' && c.peek() <= '9') {
    if (++digits > 10)
      return fail(err, LineError::kTimestamp, c.column(),
                  "timestamp: more than 10 digits of seconds");
    sec = sec * 10 + (c.take() - '0');
  }
  if (digits == 0)
    return fail(err, LineError::kTimestamp, c.column(), "timestamp: expected the seconds (digits)");
  if (sec > kMaxSeconds)
    return fail(err, LineError::kTimestamp, col + 1, "timestamp: seconds out of range");
  if (c.take() != '.') {
    return fail(err, LineError::kTimestamp, c.column() - 1,
                "timestamp: expected '.' and the fraction after the seconds");
  }
  std::uint32_t frac = 0;
  int fdigits = 0;
  while (c.peek() >= '0' && c.peek() <= '9') {
    if (++fdigits > 9)
      return fail(err, LineError::kTimestamp, c.column(), "timestamp: more than 9 fraction digits");
    frac = frac * 10u + static_cast<std::uint32_t>(c.take() - '0');
  }
  if (fdigits == 0)
    return fail(err, LineError::kTimestamp, c.column(),
                "timestamp: expected fraction digits after '.'");
  for (int k = fdigits; k < 9; ++k) frac *= 10u;
  if (c.take() != ')')
    return fail(err, LineError::kTimestamp, c.column() - 1, "timestamp: expected ')'");
  out.time_s = sec;
  out.time_ns = frac;
  out.frame.rx_time_ns = sec * 1'000'000'000 + static_cast<std::int64_t>(frac);
  return true;
}

// Hex data bytes up to `max` (stops at the end, a space or '_'); '.' allowed between bytes.
bool parse_data(Cursor& c, std::size_t max, hal::CanFrame& f, ParseError& err) {
  std::size_t n = 0;
  while (!c.end() && !is_space(c.peek()) && c.peek() != '_') {
    if (c.peek() == '.' && n > 0) {
      c.take();
      continue;
    }
    const std::size_t col = c.column();
    const char ch_hi = c.take();
    const int hi = hex_value(ch_hi);
    if (hi < 0) {
      return fail(err, LineError::kData, col,
                  "data: " + quote(std::string_view(&ch_hi, 1)) + " is not a hex digit");
    }
    const char ch_lo = c.peek();
    const int lo = hex_value(ch_lo);
    if (lo < 0) {
      if (c.end() || is_space(ch_lo) || ch_lo == '_' || ch_lo == '.') {
        return fail(err, LineError::kData, col,
                    "data: odd number of hex digits (a byte is 2 digits)");
      }
      return fail(err, LineError::kData, c.column(),
                  "data: " + quote(std::string_view(&ch_lo, 1)) + " is not a hex digit");
    }
    c.take();
    if (n >= max) {
      return fail(err, LineError::kData, col,
                  max == hal::kCanClassicMaxPayload
                      ? "data: more than 8 bytes in a classic frame (CAN FD frames use '##')"
                      : "data: more than 64 bytes in a CAN FD frame");
    }
    f.data[n++] = static_cast<std::uint8_t>(hi << 4 | lo);
  }
  f.len = static_cast<std::uint8_t>(n);
  return true;
}

}  // namespace

bool parse_line(std::string_view line, Record& out, ParseError& err) {
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  out = Record{};
  err = ParseError{};
  if (line.size() > kMaxLineChars) {
    return fail(err, LineError::kTooLong, kMaxLineChars + 1,
                "line longer than " + std::to_string(kMaxLineChars) + " characters");
  }
  Cursor c(line);
  c.skip_spaces();
  if (!parse_timestamp(c, out, err)) return false;
  if (!is_space(c.peek()))
    return fail(err, LineError::kIface, c.column(),
                "expected a space and the interface name after the timestamp");
  c.skip_spaces();
  const std::string_view iface = c.token();
  if (iface.empty())
    return fail(err, LineError::kIface, c.column(),
                "expected the interface name after the timestamp");
  if (iface.size() > kMaxIfaceChars) {
    return fail(err, LineError::kIface, c.column(),
                "interface name " + quote(iface) + " longer than 15 characters");
  }
  for (std::size_t i = 0; i < iface.size(); ++i) c.take();
  out.iface.assign(iface);
  c.skip_spaces();
  if (c.end())
    return fail(err, LineError::kSeparator, c.column(),
                "expected a frame like 123#DEADBEEF after the interface name");

  // Identifier: 3 hex digits (11-bit) or 8 (29-bit, or an error frame with CAN_ERR_FLAG).
  const std::size_t id_col = c.column();
  const std::string_view id_token = c.token();
  const std::string id_bad =
      "identifier " + quote(id_token.substr(0, id_token.find('#'))) +
      ": expected 3 hex digits (standard) or 8 (extended or error frame) before '#'";
  std::uint32_t id = 0;
  std::size_t digits = 0;
  while (!c.end() && c.peek() != '#' && !is_space(c.peek())) {
    const int v = hex_value(c.peek());
    if (v < 0 || digits >= 8) return fail(err, LineError::kIdentifier, id_col, id_bad);
    id = id << 4 | static_cast<std::uint32_t>(v);
    ++digits;
    c.take();
  }
  if (c.peek() != '#') {
    return fail(err, LineError::kSeparator, c.column(),
                digits == 0 ? "expected a frame like 123#DEADBEEF after the interface name"
                            : "expected '#' after the identifier");
  }
  hal::CanFrame& f = out.frame;
  if (digits == 3) {
    if (id > 0x7FFu)
      return fail(err, LineError::kIdentifier, id_col, "standard identifier above 0x7FF");
  } else if (digits == 8) {
    if ((id & kErrFlag) != 0) {
      if ((id & ~(kErrFlag | kErrMask)) != 0) {
        return fail(err, LineError::kIdentifier, id_col,
                    "error frame identifier with flag bits other than CAN_ERR_FLAG");
      }
      f.flags |= flag::kError;
      id &= kErrMask;
    } else if (id > 0x1FFFFFFFu) {
      return fail(err, LineError::kIdentifier, id_col, "extended identifier above 0x1FFFFFFF");
    } else {
      f.flags |= flag::kExtended;
    }
  } else {
    return fail(err, LineError::kIdentifier, id_col, id_bad);
  }
  f.id = id;
  c.take();  // '#'

  if (c.peek() == '#') {  // CAN FD
    c.take();
    if (f.is_error())
      return fail(err, LineError::kFlags, c.column() - 2,
                  "an error frame cannot be a CAN FD frame");
    const std::size_t col = c.column();
    const int flags = hex_value(c.take());
    if (flags < 0)
      return fail(err, LineError::kFlags, col,
                  "CAN FD frame: expected one hex digit of flags after '##'");
    if ((flags & 0x08) != 0)
      return fail(err, LineError::kFlags, col,
                  "CAN FD flags: unknown bit 0x8 (1 BRS, 2 ESI, 4 FDF)");
    f.flags |= flag::kFd;
    if ((flags & 0x01) != 0) f.flags |= flag::kBrs;
    if ((flags & 0x02) != 0) f.flags |= flag::kEsi;
    const std::size_t data_col = c.column();
    if (!parse_data(c, hal::kCanMaxPayload, f, err)) return false;
    if (!hal::valid_can_length(f.len, true)) {
      return fail(err, LineError::kLength, data_col,
                  "CAN FD frame of " + std::to_string(f.len) +
                      " bytes (valid FD lengths: 0-8, 12, 16, 20, 24, 32, 48, 64)");
    }
    if (c.peek() == '_')
      return fail(err, LineError::kLength, c.column(),
                  "a raw DLC ('_') is for classic 8-byte frames only");
  } else if (c.peek() == 'R' || c.peek() == 'r') {  // remote frame, optional DLC digit
    c.take();
    if (f.is_error())
      return fail(err, LineError::kRemote, c.column() - 1,
                  "an error frame cannot be a remote frame");
    f.flags |= flag::kRemote;
    if (!c.end() && !is_space(c.peek())) {
      const std::size_t col = c.column();
      const int dlc = hex_value(c.take());
      if (dlc < 0 || dlc > 8)
        return fail(err, LineError::kRemote, col,
                    "remote frame: expected a DLC digit 0-8 after 'R'");
      f.len = static_cast<std::uint8_t>(dlc);
    }
  } else {
    if (!parse_data(c, hal::kCanClassicMaxPayload, f, err)) return false;
  }
  if (c.peek() == '_') {  // raw DLC 9..15 of a classic 8-byte frame
    const std::size_t col = c.column();
    c.take();
    const int dlc = hex_value(c.take());
    if (f.len != 8 || dlc < 9) {
      return fail(err, LineError::kLength, col, "raw DLC '_X' needs 8 data bytes and X in 9..F");
    }
    out.len8_dlc = static_cast<std::uint8_t>(dlc);
  }
  if (!c.end() && !is_space(c.peek())) {
    return fail(err, LineError::kData, c.column(),
                "unexpected " + quote(c.token()) + " in the frame");
  }
  c.skip_spaces();
  if (!c.end()) {
    const std::string_view tail = c.token();
    if (tail == "T" || tail == "R") {
      out.direction = tail[0];
      for (int k = 0; k < 1; ++k) c.take();
      c.skip_spaces();
    }
  }
  if (!c.end())
    return fail(err, LineError::kTrailing, c.column(),
                "unexpected " + quote(c.rest()) + " after the frame");
  return true;
}

std::string format_frame(const hal::CanFrame& f, std::uint8_t len8_dlc) {
  static const char* const kHex = "0123456789ABCDEF";
  std::string s;
  auto hex = [&](std::uint32_t v, int digits) {
    for (int k = digits - 1; k >= 0; --k) s += kHex[(v >> (4 * k)) & 0xFu];
  };
  if (f.is_error()) {
    hex(kErrFlag | (f.id & kErrMask), 8);
  } else if (f.is_extended()) {
    hex(f.id & 0x1FFFFFFFu, 8);
  } else {
    hex(f.id & 0x7FFu, 3);
  }
  s += '#';
  const std::size_t n = f.len <= hal::kCanMaxPayload ? f.len : hal::kCanMaxPayload;
  if (f.is_fd()) {
    s += '#';
    hex(((f.flags & flag::kBrs) != 0 ? 1u : 0u) | ((f.flags & flag::kEsi) != 0 ? 2u : 0u), 1);
  } else if ((f.flags & flag::kRemote) != 0) {
    s += 'R';
    if (f.len != 0) hex(f.len, 1);
    return s;
  }
  for (std::size_t i = 0; i < n; ++i) hex(f.data[i], 2);
  if (!f.is_fd() && f.len == 8 && len8_dlc >= 9 && len8_dlc <= 15) {
    s += '_';
    hex(len8_dlc, 1);
  }
  return s;
}

Reader::Result Reader::next(Record& out, ParseError& err) {
  for (;;) {
    if (!in_.good()) return Result::kEnd;
    in_.getline(buf_, sizeof buf_);
    const auto got = static_cast<std::size_t>(in_.gcount());
    if (got == 0 && in_.eof()) return Result::kEnd;
    ++counters_.lines;
    std::size_t len = got;
    bool too_long = false;
    if (in_.fail() && !in_.eof()) {  // the line did not fit the buffer: skip the rest of it
      in_.clear();
      in_.ignore(std::numeric_limits<std::streamsize>::max(), '\n');
      too_long = true;
    } else if (!in_.eof() && len > 0) {
      --len;  // gcount counted the newline
    }
    std::string_view line(buf_, len);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (too_long || line.size() > kMaxLineChars) {
      err = ParseError{};
      err.code = LineError::kTooLong;
      err.column = kMaxLineChars + 1;
      err.message = name_ + ":" + std::to_string(counters_.lines) + ":" +
                    std::to_string(kMaxLineChars + 1) + ": line longer than " +
                    std::to_string(kMaxLineChars) + " characters (skipped)";
      ++counters_.malformed;
      return Result::kMalformed;
    }
    std::string_view probe = line;
    while (!probe.empty() && is_space(probe.back())) probe.remove_suffix(1);
    if (probe.empty()) {
      ++counters_.blank;
      continue;
    }
    if (!parse_line(line, out, err)) {
      err.message = name_ + ":" + std::to_string(counters_.lines) + ":" +
                    std::to_string(err.column) + ": " + err.message;
      ++counters_.malformed;
      return Result::kMalformed;
    }
    ++counters_.frames;
    return Result::kFrame;
  }
}

}  // namespace aslpd::canlog
