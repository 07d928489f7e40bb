// SdoClient (master/sdo_client.hpp): one expedited transfer at a time, bounded.
#include "aslpd/cia402/master/sdo_client.hpp"

#include "aslpd/cia402/cia402_hal.hpp"
#include "aslpd/cia402/master/nmt_supervisor.hpp"

namespace aslpd::cia402 {

bool SdoClient::on_reply(int d, std::uint8_t node, const Frame& f) {
  if (!pending_ || d != drive_) return false;
  parse_ = parse_sdo_reply(f, node, reply_);
  done_ = true;
  return true;
}

// Tells the server we gave up (CiA 301: abort transfer with 0x05040000, SDO timed out).
void SdoClient::send_abort(int d, std::uint16_t index, std::uint8_t sub) {
  Frame ab = sdo_upload(link_.cfg().drive[d].node_id, index, sub);
  ab.data[0] = 0x80;
  ab.data[4] = 0x00;
  ab.data[5] = 0x00;
  ab.data[6] = 0x04;
  ab.data[7] = 0x05;
  (void)link_.send(ab);
}

// One SDO transfer with the drive's timeout and retries (never retried after an abort).
Error SdoClient::transfer(int d, const Frame& req, std::uint16_t index, std::uint8_t sub,
                          bool write) {
  const DriveConfig& dc = link_.cfg().drive[d];
  Cia402Counters& counters = link_.counters();
  const SdoReply::Kind expected = write ? SdoReply::Kind::kDownloadOk : SdoReply::Kind::kUploadOk;
  const auto note = [&](Error e) {
    Cia402Fault& fault = link_.fault();
    if (fault.error == Error::kNone) {
      link_.fail(e, d);
      fault.index = index;
      fault.sub = sub;
      fault.write = write;
      fault.abort_code = e == Error::kSdoAbort ? reply_.value : 0;
    }
    return e;
  };
  for (int attempt = 0; attempt <= dc.sdo_retries; ++attempt) {
    if (attempt > 0) ++counters.sdo_retries;
    pending_ = true;
    drive_ = d;
    done_ = false;
    if (const Error e = link_.send(req); e != Error::kNone) {
      pending_ = false;
      return note(e);
    }
    ++counters.sdo_requests;
    const std::int64_t until = link_.now_ns() + Link::ns(dc.sdo_timeout_s);
    for (;;) {
      nmt_.service_heartbeat(link_.now_ns());
      const std::int64_t next_hb = nmt_.next_heartbeat_ns();
      const std::int64_t wake = next_hb < until ? next_hb : until;
      const hal::BusResult r = link_.pump(wake);  // dispatches a frame that came
      if (r == hal::BusResult::kTimeout) {
        if (link_.now_ns() >= until) break;
        continue;
      }
      if (r != hal::BusResult::kOk) {
        pending_ = false;
        return note(r == hal::BusResult::kBusOff ? Error::kBusOff : Error::kReceiveFailed);
      }
      if (!done_) continue;
      done_ = false;
      if (parse_ != Parse::kOk || reply_.index != index || reply_.sub != sub) {
        continue;  // late reply to an earlier attempt, or noise: keep waiting
      }
      pending_ = false;
      if (reply_.kind == SdoReply::Kind::kAbort) return note(Error::kSdoAbort);
      if (reply_.kind != expected) return note(Error::kSdoBadReply);
      return Error::kNone;
    }
  }
  pending_ = false;
  send_abort(d, index, sub);
  return note(Error::kSdoTimeout);
}

Error SdoClient::write(int d, std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                       std::uint8_t size) {
  return transfer(d, sdo_download(link_.cfg().drive[d].node_id, index, sub, value, size), index,
                  sub, true);
}

Error SdoClient::read(int d, std::uint16_t index, std::uint8_t sub, std::uint32_t& value) {
  const Error e =
      transfer(d, sdo_upload(link_.cfg().drive[d].node_id, index, sub), index, sub, false);
  if (e == Error::kNone) value = reply_.value;
  return e;
}

}  // namespace aslpd::cia402
