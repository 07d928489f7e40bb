// Socket's receive side: one recvmsg() per frame, and the decoding of one received
// message (frame bytes + control messages) that the batch path (socket_batch.cpp) shares.
#include <algorithm>
#include <cerrno>
#include <cstring>

#include <linux/can.h>

#include "aslpd/socketcan/socket.hpp"
#include "socket_internal.hpp"

namespace aslpd::socketcan {

using detail::cmsg_align;
using detail::kCanFdMtu;
using detail::kCanMtu;

Status Socket::receive_once(hal::CanFrame& out) noexcept {
  for (;;) {
    iovec iov{frame_buf_.data(), kCanFdMtu};
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control_buf_.data();
    msg.msg_controllen = control_buf_.size();
    const ssize_t n = ops_->recvmsg(fd_, &msg, MSG_DONTWAIT);
    if (n == -EAGAIN || n == -EWOULDBLOCK || n == -EINTR) return Status::kTimeout;
    if (n < 0) {
      ++counters_.rx_errors;
      return n == -ENETDOWN ? Status::kNetworkDown : Status::kIoError;
    }
    bool delivered = false;
    const Status s = decode_rx(frame_buf_.data(), static_cast<std::size_t>(n), msg.msg_flags, control_buf_.data(),
                               std::min<std::size_t>(msg.msg_controllen, control_buf_.size()), out, delivered);
    if (s != Status::kOk || delivered) return s;
    // Filtered out (queued before set_filters()): read the next one.
  }
}

Status Socket::decode_rx(const std::byte* buf, std::size_t size, int msg_flags, const std::byte* control,
                         std::size_t clen, hal::CanFrame& out, bool& delivered) noexcept {
  delivered = false;
  if ((size != kCanMtu && size != kCanFdMtu) || (msg_flags & MSG_TRUNC) != 0) {
    ++counters_.rx_short;
    return Status::kShortRead;
  }
  canfd_frame k{};
  std::memcpy(&k, buf, size);
  const bool fd = size == kCanFdMtu;

  // Control messages: timestamp and the kernel's drop count.
  std::int64_t stamp = 0;
  std::size_t off = 0;
  while (off + sizeof(cmsghdr) <= clen) {
    cmsghdr h{};
    std::memcpy(&h, control + off, sizeof h);
    if (h.cmsg_len < sizeof(cmsghdr) || off + h.cmsg_len > clen) break;
    const std::byte* payload = control + off + cmsg_align(sizeof(cmsghdr));
    const std::size_t plen = h.cmsg_len - cmsg_align(sizeof(cmsghdr));
    if (h.cmsg_level == SOL_SOCKET && h.cmsg_type == SO_TIMESTAMPNS && plen >= sizeof(timespec)) {
      timespec ts{};
      std::memcpy(&ts, payload, sizeof ts);
      stamp = static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
    } else if (h.cmsg_level == SOL_SOCKET && h.cmsg_type == SO_RXQ_OVFL && plen >= sizeof(std::uint32_t)) {
      std::uint32_t drops = 0;
      std::memcpy(&drops, payload, sizeof drops);
      // Cumulative since the socket was created.
      counters_.rx_dropped = std::max<std::uint64_t>(counters_.rx_dropped, drops);
    }
    off += cmsg_align(h.cmsg_len);
  }

  if ((k.can_id & CAN_ERR_FLAG) != 0) {
    out.id = k.can_id & CAN_ERR_MASK;
    out.flags = hal::can_flag::kError;
    out.len = std::min<std::uint8_t>(k.len, static_cast<std::uint8_t>(hal::kCanClassicMaxPayload));
  } else {
    if (!matches_filters(k.can_id)) {
      ++counters_.rx_filtered;
      return Status::kOk;  // queued before set_filters(): not for us
    }
    const bool ext = (k.can_id & CAN_EFF_FLAG) != 0;
    if (!hal::valid_can_length(k.len, fd)) {
      ++counters_.rx_short;
      return Status::kShortRead;
    }
    out.id = k.can_id & (ext ? CAN_EFF_MASK : CAN_SFF_MASK);
    out.len = k.len;
    std::uint8_t fl = 0;
    if (ext) fl |= hal::can_flag::kExtended;
    if ((k.can_id & CAN_RTR_FLAG) != 0 && !fd) fl |= hal::can_flag::kRemote;
    if (fd) {
      fl |= hal::can_flag::kFd;
      if ((k.flags & CANFD_BRS) != 0) fl |= hal::can_flag::kBrs;
      if ((k.flags & CANFD_ESI) != 0) fl |= hal::can_flag::kEsi;
    }
    out.flags = fl;
  }
  std::memcpy(out.data.data(), k.data, sizeof k.data);
  out.rx_time_ns = stamp;
  if (out.is_error()) {
    account_error(out);
  } else {
    ++counters_.rx_frames;
  }
  delivered = true;
  return Status::kOk;
}

}  // namespace aslpd::socketcan
