// The syscall seam of the SocketCAN transport.
//
// Every system call the transport makes goes through SocketOps, so a test double can
// inject what vcan never produces (ENOBUFS, EAGAIN, short reads, error frames, bus-off)
// and tests run on kernels without CAN. Each method mirrors one syscall but returns
// the result or -errno (like the kernel), never touching errno, so doubles stay simple.
//
// Cost: one virtual call on top of the syscall. PosixSocketOps holds no state.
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
  std::int64_t monotonic_ns() noexcept override;
};

// A stateless PosixSocketOps shared by default-constructed sockets (it has no state, so
// sharing it is not a hidden global: it is the kernel's syscall table by another name).
[[nodiscard]] SocketOps& posix_socket_ops() noexcept;

}  // namespace aslpd::socketcan
