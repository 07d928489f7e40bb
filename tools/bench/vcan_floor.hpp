// The raw-socket floors of the CAN path, shared by aslpd_vcan_bench and
// aslpd_timing's CAN suites: the same frames the protocol exchanges per cycle
// (same count, ids and sizes), over the same socket set-up the backends use,
// with no protocol logic at either end. What ours costs beyond them is ours.
//  - sim_lockstep_floor: one TORQUE-sized FD frame out, one STATE-sized FD
//    frame back per tick (torque_len / state_len of the sim protocol); the
//    echo in a forked child, as the plant is its own process. Sockets:
//    socketcan::SocketCanBus, controller side and plant side, as SimCanHal and
//    `aslpd plant` open them.
//  - cia402_floor: per cycle `drives` RPDO1-sized frames (4 B) and a SYNC
//    (0 B) out, `drives` TPDO1-sized frames (8 B) back; the echo answers each
//    SYNC from a thread, as the virtual drives run in aslpd_timing. Sockets:
//    socketcan::SocketCanBus, master side and all-frames side, as Cia402Hal and
//    the drives open them.
//    batched = true: the same frames, but the master sends its RPDOs + SYNC in one
//    send_batch (one sendmmsg) and takes the TPDOs with receive_batch (recvmmsg),
//    and the echo answers a SYNC with one send_batch of its TPDOs: the floor of a
//    batching master (issue 20), next to the per-frame one.
// Each fills cycle_ns[i] with the time of cycle i (send of its first frame to
// receipt of its last reply) and returns "" or what failed. Set-up allocates;
// the timed loop does not (the span is the caller's).
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace aslpd::bench {

std::int64_t monotonic_ns();

std::string sim_lockstep_floor(const char* iface, int joints, std::span<std::int64_t> cycle_ns);
// echo_cpu_ns (if given): the echo thread's CPU time over the run (CLOCK_THREAD_CPUTIME_ID).
std::string cia402_floor(const char* iface, int drives, std::span<std::int64_t> cycle_ns,
                         bool batched = false, std::int64_t* echo_cpu_ns = nullptr);

// `aslpd plant --iface IFACE --quiet EXTRA...` as its own process; -1 on failure.
pid_t spawn_plant(const std::string& aslpd_cli, const char* iface,
                  const std::vector<std::string>& extra);
// SIGTERM, then wait for it.
void stop_child(pid_t pid);

}  // namespace aslpd::bench
