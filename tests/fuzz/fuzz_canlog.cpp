// Fuzz target: the candump -L reader (tools/canlog) and the CANopen decoder behind
// `aslpd decode`, on arbitrary text. Invariants beyond "no sanitizer report": every line is
// counted once (frames + malformed + blank == lines); every record is a frame the kernel
// could carry (valid length for classic / FD, id in range, no remote FD or error FD);
// writing a record back in candump syntax and reading it again gives the same frame; a
// malformed line's message names the log and a line number; decoding never fails.
#include <sstream>
#include <string>

#include "aslpd/canlog/candump_reader.hpp"
#include "aslpd/canlog/canopen_decode.hpp"
#include "fuzz_common.hpp"

namespace cl = aslpd::canlog;
namespace flag = aslpd::hal::can_flag;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  cl::Reader reader(in, "fuzz.log");
  cl::Record r;
  cl::ParseError err;
  for (;;) {
    const cl::Reader::Result res = reader.next(r, err);
    if (res == cl::Reader::Result::kEnd) break;
    if (res == cl::Reader::Result::kMalformed) {
      ASLPD_FUZZ_CHECK(err.code != cl::LineError::kNone);
      ASLPD_FUZZ_CHECK(err.message.rfind("fuzz.log:", 0) == 0);
      continue;
    }
    const aslpd::hal::CanFrame& f = r.frame;
    ASLPD_FUZZ_CHECK(aslpd::hal::valid_can_length(f.len, f.is_fd()));
    ASLPD_FUZZ_CHECK(f.id <= (f.is_extended() || f.is_error() ? 0x1FFFFFFFu : 0x7FFu));
    ASLPD_FUZZ_CHECK(!(f.is_fd() && ((f.flags & flag::kRemote) != 0 || f.is_error())));
    ASLPD_FUZZ_CHECK(r.iface.size() >= 1 && r.iface.size() <= cl::kMaxIfaceChars);
    ASLPD_FUZZ_CHECK(r.time_ns < 1'000'000'000u);
    const std::string text = cl::format_frame(f, r.len8_dlc);
    cl::Record again;
    cl::ParseError e2;
    ASLPD_FUZZ_CHECK(cl::parse_line("(1.000000) x " + text, again, e2));
    ASLPD_FUZZ_CHECK(again.frame.id == f.id && again.frame.len == f.len &&
                     again.frame.flags == f.flags && again.len8_dlc == r.len8_dlc);
    if ((f.flags & flag::kRemote) == 0) {
      for (std::size_t i = 0; i < f.len; ++i) ASLPD_FUZZ_CHECK(again.frame.data[i] == f.data[i]);
    }
    const cl::Decoded d = cl::decode_frame(f);
    ASLPD_FUZZ_CHECK(!d.service.empty() && !d.text.empty());
    ASLPD_FUZZ_CHECK(d.node >= -1 && d.node <= 127);
    (void)cl::text_line(r, d);
    (void)cl::json_line(r, d);
  }
  const cl::Counters& c = reader.counters();
  ASLPD_FUZZ_CHECK(c.frames + c.malformed + c.blank == c.lines);
  return 0;
}
