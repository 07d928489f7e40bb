// The syscall seam of the SocketCAN transport.
//
// Every system call the transport makes goes through SocketOps, so a test double can
// inject what vcan never produces (ENOBUFS, EAGAIN, short reads, error frames, bus-off)
// and tests run on kernels without CAN. Each method mirrors one syscall but returns
// the result or -errno (like the kernel), never touching errno, so doubles stay simple.
//
// Cost: one virtual call on top of the syscall. PosixSocketOps holds no state.
// sendmmsg/recvmmsg have defaults that loop over send()/recvmsg() with the kernel's
// partial-result rule (count done if any, else -errno of the first), so a double that
// scripts single frames scripts batches too, and injects errors mid-batch for free.
#pragma once

#include <cstddef>
#include <cstdint>

#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/types.h>
#include <time.h>

namespace aslpd::socketcan {

class SocketOps {
 public:
  virtual ~SocketOps() = default;
  virtual int socket(int domain, int type, int protocol) noexcept = 0;  // fd or -errno
  virtual int close(int fd) noexcept = 0;
  virtual int setsockopt(int fd, int level, int name, const void* value, socklen_t len) noexcept = 0;
  virtual int getsockopt(int fd, int level, int name, void* value, socklen_t* len) noexcept = 0;
  virtual int bind(int fd, const sockaddr* addr, socklen_t len) noexcept = 0;
  // ioctl(fd, request, ifr) for the SIOCGIF* requests.
  virtual int ioctl_ifreq(int fd, unsigned long request, ifreq* ifr) noexcept = 0;
  // ppoll with a relative timeout (nullptr = forever); number of ready fds or -errno.
  virtual int ppoll(pollfd* fds, nfds_t nfds, const timespec* timeout) noexcept = 0;
  virtual ssize_t send(int fd, const void* buf, std::size_t len, int flags) noexcept = 0;
  virtual ssize_t recvmsg(int fd, msghdr* msg, int flags) noexcept = 0;
  // Each message: one iovec (one frame). Messages done, or -errno if none was.
  // (Defined here, not in a .cpp: the library builds without RTTI, and an out-of-line
  // virtual would make that .cpp the only home of SocketOps' typeinfo, which the test
  // doubles, built with RTTI, need.)
  virtual int sendmmsg(int fd, mmsghdr* msgs, unsigned int count, int flags) noexcept {
    for (unsigned int i = 0; i < count; ++i) {
      const iovec& v = msgs[i].msg_hdr.msg_iov[0];
      const ssize_t r = send(fd, v.iov_base, v.iov_len, flags);
      if (r < 0) return i > 0 ? static_cast<int>(i) : static_cast<int>(r);
      msgs[i].msg_len = static_cast<unsigned int>(r);
    }
    return static_cast<int>(count);
  }
  // Never waits (the socket is non-blocking and callers pass MSG_DONTWAIT): no timeout.
  virtual int recvmmsg(int fd, mmsghdr* msgs, unsigned int count, int flags) noexcept {
    for (unsigned int i = 0; i < count; ++i) {
      const ssize_t r = recvmsg(fd, &msgs[i].msg_hdr, flags);
      if (r < 0) return i > 0 ? static_cast<int>(i) : static_cast<int>(r);
      msgs[i].msg_len = static_cast<unsigned int>(r);
    }
    return static_cast<int>(count);
  }
  // CLOCK_MONOTONIC in ns: deadlines are absolute times on this clock.
  virtual std::int64_t monotonic_ns() noexcept = 0;
};

// The real thing: direct syscalls.
class PosixSocketOps final : public SocketOps {
 public:
  int socket(int domain, int type, int protocol) noexcept override;
  int close(int fd) noexcept override;
  int setsockopt(int fd, int level, int name, const void* value, socklen_t len) noexcept override;
  int getsockopt(int fd, int level, int name, void* value, socklen_t* len) noexcept override;
  int bind(int fd, const sockaddr* addr, socklen_t len) noexcept override;
  int ioctl_ifreq(int fd, unsigned long request, ifreq* ifr) noexcept override;
  int ppoll(pollfd* fds, nfds_t nfds, const timespec* timeout) noexcept override;
  ssize_t send(int fd, const void* buf, std::size_t len, int flags) noexcept override;
  ssize_t recvmsg(int fd, msghdr* msg, int flags) noexcept override;
  int sendmmsg(int fd, mmsghdr* msgs, unsigned int count, int flags) noexcept override;
  int recvmmsg(int fd, mmsghdr* msgs, unsigned int count, int flags) noexcept override;
  std::int64_t monotonic_ns() noexcept override;
};

// A stateless PosixSocketOps shared by default-constructed sockets (it has no state, so
// sharing it is not a hidden global: it is the kernel's syscall table by another name).
[[nodiscard]] SocketOps& posix_socket_ops() noexcept;

}  // namespace aslpd::socketcan
