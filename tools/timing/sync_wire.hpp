// The SYNC on the wire next to the loop's wake latency, from the same paced run
// (issue 20). The real Cia402Hal + controller run kPaced on PosixClock (clock_nanosleep,
// absolute deadlines) at the drives' plant rate against the virtual drives' thread; a
// CycleObserver keeps each cycle's wake latency (wake - deadline), and a
// socketcan::SyncWireTap on the same interface stamps every SYNC the HAL sends. The
// SYNC of tick k is paired with deadline k (socketcan::wire_latency), so
//   wire latency = wake latency + read_state (the TPDOs of SYNC k-1) + the step +
//                  the RPDOs before it + the send of SYNC itself (and, on a real
//                  controller, queueing and arbitration up to TX completion).
// Both are on CLOCK_MONOTONIC (the tap converts the kernel's CLOCK_REALTIME stamps).
#pragma once

#include "can_path.hpp"
#include "report.hpp"

namespace aslpd::timing {

// One paced run of `cycles` ticks with `drives` drives; batched: the RPDOs go out with
// the SYNC in one send_batch (BatchingBus), as after the lead's merge.
SyncWireRun run_sync_wire(const CanOptions& options, int drives, double rate_hz, bool batched,
                          int repeat);

}  // namespace aslpd::timing
