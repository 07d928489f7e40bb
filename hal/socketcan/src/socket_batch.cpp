// Socket's batch path (issue 20): a CiA 402 cycle's frames in one sendmmsg(), a burst of
// replies in one recvmmsg(). Per frame the semantics are send()'s and receive()'s (same
// encoding, counters, ENOBUFS and deadline rules); only the number of syscalls differs.
// The kernel arrays live on the stack (sizes in socket.hpp), so the Socket stays small
// and a batch never shares buffers with a single-frame call.
#include <algorithm>
#include <array>
#include <cerrno>

#include "aslpd/socketcan/socket.hpp"
#include "socket_internal.hpp"

namespace aslpd::socketcan {

using detail::kCanFdMtu;
using detail::to_timespec;

namespace {
constexpr std::size_t kControlBytes = 128;  // as Socket::control_buf_: timespec + u32 cmsgs
constexpr std::size_t kRxStride = 80;       // canfd_frame (72 B), 8-byte aligned
}  // namespace

Status Socket::wait_ready(short events, std::int64_t deadline_ns) noexcept {
  const std::int64_t left = deadline_ns - ops_->monotonic_ns();
  if (left <= 0) return Status::kTimeout;
  pollfd p{fd_, events, 0};
  const timespec ts = to_timespec(left);
  const int r = ops_->ppoll(&p, 1, &ts);
  return r < 0 && r != -EINTR ? Status::kIoError : Status::kOk;
}

Status Socket::send_batch(const hal::CanFrame* frames, int count, std::int64_t deadline_ns, int& sent) noexcept {
  sent = 0;
  if (fd_ < 0) return Status::kNotOpen;
  while (sent < count) {
    int done = 0;
    const Status s = send_chunk(frames + sent, std::min(kMaxBatch, count - sent), deadline_ns, done);
    sent += done;
    if (s != Status::kOk) return s;
  }
  return Status::kOk;
}

Status Socket::send_chunk(const hal::CanFrame* frames, int count, std::int64_t deadline_ns, int& sent) noexcept {
  alignas(8) std::array<std::array<std::byte, kCanFdMtu>, kMaxBatch> buf;
  std::array<std::size_t, kMaxBatch> size{};
  std::array<iovec, kMaxBatch> iov{};
  std::array<mmsghdr, kMaxBatch> msgs{};
  // Encode first: an invalid frame ends the batch there, and the frames before it go.
  int valid = 0;
  Status refused = Status::kOk;
  for (; valid < count; ++valid) {
    const auto i = static_cast<std::size_t>(valid);
    refused = encode_tx(frames[valid], buf[i].data(), size[i]);
    if (refused != Status::kOk) break;
    iov[i] = iovec{buf[i].data(), size[i]};
    msgs[i].msg_hdr.msg_iov = &iov[i];
    msgs[i].msg_hdr.msg_iovlen = 1;
  }
  sent = 0;
  while (sent < valid) {
    const auto first = static_cast<std::size_t>(sent);
    const int r = ops_->sendmmsg(fd_, &msgs[first], static_cast<unsigned int>(valid - sent), MSG_DONTWAIT);
    if (r > 0) {
      for (int j = sent; j < sent + r; ++j) {
        const auto i = static_cast<std::size_t>(j);
        if (msgs[i].msg_len != size[i]) {
          ++counters_.tx_errors;
          sent = j;
          return Status::kShortWrite;
        }
        ++counters_.tx_frames;
      }
      // Partial: the kernel stopped at a frame and dropped its errno (sendmmsg reports
      // only the count); retrying the rest at once gets the reason, or sends them.
      sent += r;
      continue;
    }
    // r == 0 does not happen for count > 0; treat it as EAGAIN so the deadline bounds it.
    const Status s = r == 0 ? Status::kTimeout : tx_errno(r);
    if (r == 0) ++counters_.tx_would_block;
    if (s != Status::kTimeout) return s;  // ENOBUFS and the rest: at once, as send()
    const Status w = wait_ready(POLLOUT, deadline_ns);
    if (w == Status::kTimeout) {
      ++counters_.tx_timeouts;
      return Status::kTimeout;
    }
    if (w != Status::kOk) {
      ++counters_.tx_errors;
      return w;
    }
  }
  return refused;
}

int Socket::receive_chunk(hal::CanFrame* frames, int max, Status& status, bool& full) noexcept {
  alignas(8) std::array<std::array<std::byte, kRxStride>, kMaxBatch> buf;
  alignas(8) std::array<std::array<std::byte, kControlBytes>, kMaxBatch> control;
  std::array<iovec, kMaxBatch> iov{};
  std::array<mmsghdr, kMaxBatch> msgs{};
  const int n = std::min(max, kMaxBatch);
  for (int j = 0; j < n; ++j) {
    const auto i = static_cast<std::size_t>(j);
    iov[i] = iovec{buf[i].data(), kCanFdMtu};
    msgs[i].msg_hdr.msg_iov = &iov[i];
    msgs[i].msg_hdr.msg_iovlen = 1;
    msgs[i].msg_hdr.msg_control = control[i].data();
    msgs[i].msg_hdr.msg_controllen = kControlBytes;
  }
  full = false;
  const int r = ops_->recvmmsg(fd_, msgs.data(), static_cast<unsigned int>(n), MSG_DONTWAIT);
  if (r == -EAGAIN || r == -EWOULDBLOCK || r == -EINTR || r == 0) {
    status = Status::kTimeout;
    return 0;
  }
  if (r < 0) {
    ++counters_.rx_errors;
    status = r == -ENETDOWN ? Status::kNetworkDown : Status::kIoError;
    return 0;
  }
  full = r == n;
  int out = 0;
  for (int j = 0; j < r; ++j) {
    const auto i = static_cast<std::size_t>(j);
    bool delivered = false;
    const Status d = decode_rx(buf[i].data(), msgs[i].msg_len, msgs[i].msg_hdr.msg_flags, control[i].data(),
                               std::min<std::size_t>(msgs[i].msg_hdr.msg_controllen, kControlBytes), frames[out],
                               delivered);
    // Short reads are counted by decode_rx and skipped: the rest of the burst is good.
    if (d == Status::kOk && delivered) ++out;
  }
  status = out > 0 ? Status::kOk : Status::kTimeout;
  return out;
}

Status Socket::receive_batch(hal::CanFrame* frames, int max, std::int64_t deadline_ns, int& got) noexcept {
  got = 0;
  if (fd_ < 0) return Status::kNotOpen;
  if (max <= 0) return Status::kOk;
  bool full = false;
  for (;;) {  // the first frame: wait as receive() does
    Status s = Status::kOk;
    got = receive_chunk(frames, max, s, full);
    if (got > 0) break;
    if (s != Status::kTimeout) return s;
    if (full) continue;  // a full chunk of filtered frames: more may be queued
    const Status w = wait_ready(POLLIN, deadline_ns);
    if (w == Status::kTimeout) {
      ++counters_.rx_timeouts;
      return Status::kTimeout;
    }
    if (w != Status::kOk) {
      ++counters_.rx_errors;
      return w;
    }
  }
  // A full chunk means the queue may hold more: take it without waiting.
  while (full && got < max) {
    Status s = Status::kOk;
    got += receive_chunk(frames + got, max - got, s, full);
    if (s != Status::kOk && s != Status::kTimeout) return s;
  }
  return Status::kOk;
}

}  // namespace aslpd::socketcan
