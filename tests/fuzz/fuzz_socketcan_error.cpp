// Fuzz target: SocketCAN error-frame decoding (hal/socketcan decode_error()).
// Input: [u32 id/class bits][u8 len][u8 flags][data...]. Invariants: a frame
// without the error flag decodes to the default; the implied bus state is the
// most severe one the class bits and controller bits say; details are only
// taken when their class bit is set.
#include <cstring>

#include "aslpd/socketcan/error_frame.hpp"
#include "fuzz_common.hpp"

namespace cs = aslpd::socketcan;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  aslpd::fuzz::Bytes in(data, size);
  aslpd::hal::CanFrame f{};
  f.id = in.u32();
  f.len = in.u8();
  f.flags = in.u8();
  for (std::size_t i = 0; i < aslpd::hal::kCanMaxPayload && !in.done(); ++i) f.data[i] = in.u8();
  (void)aslpd::hal::valid_can_length(f.len, f.is_fd());
  const cs::ErrorInfo e = cs::decode_error(f);
  ASLPD_FUZZ_CHECK(cs::to_string(e.state) != nullptr);
  if (!f.is_error()) {
    const cs::ErrorInfo d{};
    ASLPD_FUZZ_CHECK(!e.implies_state && !e.bus_off && !e.controller && e.tx_error_count == 0 &&
                     e.controller_bits == d.controller_bits);
    return 0;
  }
  if (e.bus_off) ASLPD_FUZZ_CHECK(e.implies_state && e.state == cs::BusState::kBusOff);
  if (!e.controller) ASLPD_FUZZ_CHECK(e.controller_bits == 0);
  if (!e.has_counters) ASLPD_FUZZ_CHECK(e.tx_error_count == 0 && e.rx_error_count == 0);
  if (!e.implies_state) ASLPD_FUZZ_CHECK(e.state == cs::BusState::kErrorActive);
  return 0;
}
