// The candump -L reader (tools/canlog) against lines written by hand in can-utils' log
// format (lib.c: "(sec.usec) iface id#data", 3 or 8 hex digits of id, '##' + flags digit for
// CAN FD, 'R' for remote frames, CAN_ERR_FLAG 0x20000000 in an error frame's id).
#include <gtest/gtest.h>

#include <sstream>
#include <string>

#include "aslpd/canlog/candump_reader.hpp"

namespace aslpd::canlog {
namespace {

namespace flag = hal::can_flag;

Record parse_ok(const std::string& line) {
  Record r;
  ParseError e;
  EXPECT_TRUE(parse_line(line, r, e)) << line << ": " << e.message;
  return r;
}

TEST(CandumpReader, ClassicStandardFrame) {
  const Record r = parse_ok("(1700000000.123456) vcan0 123#DEADBEEF");
  EXPECT_EQ(r.time_s, 1700000000);
  EXPECT_EQ(r.time_ns, 123456000u);
  EXPECT_EQ(r.frame.rx_time_ns, 1700000000123456000);
  EXPECT_EQ(r.iface, "vcan0");
  EXPECT_EQ(r.frame.id, 0x123u);
  EXPECT_EQ(r.frame.flags, 0);
  ASSERT_EQ(r.frame.len, 4);
  EXPECT_EQ(r.frame.data[0], 0xDE);
  EXPECT_EQ(r.frame.data[1], 0xAD);
  EXPECT_EQ(r.frame.data[2], 0xBE);
  EXPECT_EQ(r.frame.data[3], 0xEF);
  EXPECT_EQ(r.direction, '\0');
}

TEST(CandumpReader, EmptyExtendedRemoteAndLowercase) {
  Record r = parse_ok("(0000000001.000001) can1 080#");
  EXPECT_EQ(r.frame.id, 0x080u);
  EXPECT_EQ(r.frame.len, 0);
  EXPECT_EQ(r.time_ns, 1000u);
  r = parse_ok("(1700000000.000000) can1 12345678#00");
  EXPECT_EQ(r.frame.id, 0x12345678u);
  EXPECT_EQ(r.frame.flags, flag::kExtended);
  EXPECT_EQ(r.frame.len, 1);
  r = parse_ok("(1700000000.000000) vcan0 701#R");
  EXPECT_EQ(r.frame.id, 0x701u);
  EXPECT_EQ(r.frame.flags, flag::kRemote);
  EXPECT_EQ(r.frame.len, 0);
  r = parse_ok("(1700000000.000000) vcan0 701#R1");
  EXPECT_EQ(r.frame.len, 1);
  r = parse_ok("(1700000000.000000) vcan0 1ab#de.ad");  // canplayer accepts both
  EXPECT_EQ(r.frame.id, 0x1ABu);
  ASSERT_EQ(r.frame.len, 2);
  EXPECT_EQ(r.frame.data[1], 0xAD);
}

TEST(CandumpReader, CanFdFrameWithFlags) {
  // 12 bytes, BRS (1) | ESI (2).
  const Record r = parse_ok("(1700000000.5) vcan0 101##3000102030405060708090A0B");
  EXPECT_EQ(r.time_ns, 500000000u);
  EXPECT_EQ(r.frame.id, 0x101u);
  EXPECT_EQ(r.frame.flags, flag::kFd | flag::kBrs | flag::kEsi);
  ASSERT_EQ(r.frame.len, 12);
  EXPECT_EQ(r.frame.data[0], 0x00);
  EXPECT_EQ(r.frame.data[11], 0x0B);
  const Record e = parse_ok("(1700000000.5) vcan0 105##4");  // FDF flag only, no data
  EXPECT_EQ(e.frame.flags, flag::kFd);
  EXPECT_EQ(e.frame.len, 0);
}

TEST(CandumpReader, ErrorFrameRawDlcAndDirection) {
  Record r = parse_ok("(1700000000.000000) vcan0 20000004#0020000000000000");
  EXPECT_EQ(r.frame.flags, flag::kError);
  EXPECT_EQ(r.frame.id, 0x04u);  // CAN_ERR_CRTL, flag stripped
  EXPECT_EQ(r.frame.len, 8);
  EXPECT_EQ(r.frame.data[1], 0x20);
  r = parse_ok("(1700000000.000000) vcan0 123#1122334455667788_C");
  EXPECT_EQ(r.frame.len, 8);
  EXPECT_EQ(r.len8_dlc, 12);
  r = parse_ok("(1700000000.000000)  vcan0 123#11 T\r");
  EXPECT_EQ(r.direction, 'T');
  EXPECT_EQ(r.frame.len, 1);
}

struct Bad {
  const char* line;
  LineError code;
  std::size_t column;
  const char* message;  // a part of the message
};

TEST(CandumpReader, MalformedLinesNameTheColumnAndTheProblem) {
  const Bad cases[] = {
      {"1700000000.123456) vcan0 123#00", LineError::kTimestamp, 1, "expected '('"},
      {"(17000000001.123456) vcan0 123#00", LineError::kTimestamp, 12, "more than 10 digits"},
      {"(1700000000.) vcan0 123#00", LineError::kTimestamp, 13, "fraction digits"},
      {"(1700000000,5) vcan0 123#00", LineError::kTimestamp, 12, "expected '.'"},
      {"(1700000000.1234567890) vcan0 123#00", LineError::kTimestamp, 22, "more than 9 fraction"},
      {"(1700000000.5 vcan0 123#00", LineError::kTimestamp, 14, "expected ')'"},
      {"(1700000000.5)vcan0 123#00", LineError::kIface, 15, "a space and the interface"},
      {"(1700000000.5) vcan0", LineError::kSeparator, 21, "expected a frame"},
      {"(1700000000.5) averyveryverylongif 123#00", LineError::kIface, 16, "longer than 15"},
      {"(1700000000.5) vcan0 1234#00", LineError::kIdentifier, 22,
       "identifier '1234': expected 3 hex digits"},
      {"(1700000000.5) vcan0 800#00", LineError::kIdentifier, 22, "above 0x7FF"},
      {"(1700000000.5) vcan0 40000000#00", LineError::kIdentifier, 22, "above 0x1FFFFFFF"},
      {"(1700000000.5) vcan0 60000000#00", LineError::kIdentifier, 22, "other than CAN_ERR_FLAG"},
      {"(1700000000.5) vcan0 12G#00", LineError::kIdentifier, 22, "'12G'"},
      {"(1700000000.5) vcan0 123", LineError::kSeparator, 25, "expected '#'"},
      {"(1700000000.5) vcan0 123#ABC", LineError::kData, 28, "odd number"},
      {"(1700000000.5) vcan0 123#0G", LineError::kData, 27, "'G' is not a hex digit"},
      {"(1700000000.5) vcan0 123#001122334455667788", LineError::kData, 42, "more than 8 bytes"},
      {"(1700000000.5) vcan0 123##", LineError::kFlags, 27, "one hex digit of flags"},
      {"(1700000000.5) vcan0 123##8", LineError::kFlags, 27, "unknown bit"},
      {"(1700000000.5) vcan0 123##0000102030405060708", LineError::kLength, 28, "9 bytes"},
      {"(1700000000.5) vcan0 20000004##0", LineError::kFlags, 30, "error frame cannot be a CAN FD"},
      {"(1700000000.5) vcan0 123#R9", LineError::kRemote, 27, "DLC digit 0-8"},
      {"(1700000000.5) vcan0 123#00_C", LineError::kLength, 28, "needs 8 data bytes"},
      {"(1700000000.5) vcan0 123#1122334455667788_3", LineError::kLength, 42, "X in 9..F"},
      {"(1700000000.5) vcan0 123#00 extra", LineError::kTrailing, 29, "'extra' after the frame"},
      {"(1700000000.5) vcan0 123#00 T R", LineError::kTrailing, 31, "'R' after"},
  };
  for (const Bad& b : cases) {
    Record r;
    ParseError e;
    EXPECT_FALSE(parse_line(b.line, r, e)) << b.line;
    EXPECT_EQ(e.code, b.code) << b.line << ": " << e.message;
    EXPECT_EQ(e.column, b.column) << b.line << ": " << e.message;
    EXPECT_NE(e.message.find(b.message), std::string::npos) << b.line << ": " << e.message;
  }
}

TEST(CandumpReader, ReaderReportsAndSkipsBadLinesAndCountsEverything) {
  std::string log =
      "(1700000000.000001) vcan0 701#00\n"
      "\n"
      "(1700000000.000002) vcan0 1234#00\n"
      "(1700000000.000003) vcan0 000#0101\r\n"
      "(1700000000.000004) vcan0 123#" +
      std::string(300, '0') +
      "\n"
      "   \n"
      "(1700000000.000005) vcan0 080#";  // no newline at the end
  std::istringstream in(log);
  Reader reader(in, "bus.log");
  Record r;
  ParseError e;
  ASSERT_EQ(reader.next(r, e), Reader::Result::kFrame);
  EXPECT_EQ(r.frame.id, 0x701u);
  ASSERT_EQ(reader.next(r, e), Reader::Result::kMalformed);
  EXPECT_EQ(e.message.rfind("bus.log:3:27: identifier '1234'", 0), 0u) << e.message;
  ASSERT_EQ(reader.next(r, e), Reader::Result::kFrame);
  EXPECT_EQ(r.frame.id, 0x000u);
  EXPECT_EQ(r.frame.len, 2);
  ASSERT_EQ(reader.next(r, e), Reader::Result::kMalformed);
  EXPECT_EQ(e.code, LineError::kTooLong);
  EXPECT_EQ(e.message, "bus.log:5:257: line longer than 256 characters (skipped)");
  ASSERT_EQ(reader.next(r, e), Reader::Result::kFrame);
  EXPECT_EQ(r.frame.id, 0x080u);
  EXPECT_EQ(r.time_ns, 5000u);
  EXPECT_EQ(reader.next(r, e), Reader::Result::kEnd);
  EXPECT_EQ(reader.next(r, e), Reader::Result::kEnd);
  const Counters& c = reader.counters();
  EXPECT_EQ(c.lines, 7u);
  EXPECT_EQ(c.frames, 3u);
  EXPECT_EQ(c.malformed, 2u);
  EXPECT_EQ(c.blank, 2u);
}

TEST(CandumpReader, FormatFrameWritesCandumpSyntax) {
  hal::CanFrame f{};
  f.id = 0x701;
  f.len = 1;
  EXPECT_EQ(format_frame(f), "701#00");
  f.id = 0x080;
  f.len = 0;
  EXPECT_EQ(format_frame(f), "080#");
  f.id = 0x1ABCDEF0;
  f.flags = flag::kExtended;
  f.len = 2;
  f.data[0] = 0xCA;
  f.data[1] = 0xFE;
  EXPECT_EQ(format_frame(f), "1ABCDEF0#CAFE");
  f.flags = flag::kExtended | flag::kRemote;
  EXPECT_EQ(format_frame(f), "1ABCDEF0#R2");
  f.id = 0x101;
  f.flags = flag::kFd | flag::kBrs;
  f.len = 12;
  EXPECT_EQ(format_frame(f), "101##1CAFE00000000000000000000");
  f.id = 0x040;
  f.flags = flag::kError;
  f.len = 8;
  EXPECT_EQ(format_frame(f), "20000040#CAFE000000000000");
  f.id = 0x123;
  f.flags = 0;
  EXPECT_EQ(format_frame(f, 0xC), "123#CAFE000000000000_C");
}

}  // namespace
}  // namespace aslpd::canlog
