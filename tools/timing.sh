#!/usr/bin/env bash
# The CAN path of aslpd_timing where the host has no vcan0: runs the tool
# through tools/vm/with-vcan.sh (natively if vcan0 exists, else in the qemu VM
# of docs/vcan-vm.md), by default the CAN suites only (--no-wake --no-compute:
# wake latency and compute inside a software-emulated VM measure the emulator),
# writing out/timing/vcan/timing.json with "ran_in" set. Arguments go to
# aslpd_timing and replace those defaults (e.g. `tools/timing.sh --can-repeats 5
# --no-wake --no-compute`). Build first: cmake --build --preset release
# --target aslpd_timing.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
bin=$root/build/release/tools/timing/aslpd_timing
[ -x "$bin" ] || { echo "timing.sh: $bin not built (cmake --build --preset release --target aslpd_timing)" >&2; exit 2; }
out=${ASLPD_TIMING_OUT:-$root/out/timing/vcan}
mkdir -p "$out"
if [ $# -eq 0 ]; then set -- --no-wake --no-compute; fi
# One vCPU: the echo and the loop hand frames over on one CPU. With the runner's
# default of two, measured here, cross-vCPU wake-ups of the emulated guest waited
# for its 4 ms timer tick (p50 4.0 ms per cycle for ours and floor alike).
export ASLPD_VM_CPUS=${ASLPD_VM_CPUS:-1}
export ASLPD_VM_RW=${ASLPD_VM_RW:+$ASLPD_VM_RW:}$out
exec "$root/tools/vm/with-vcan.sh" -- "$bin" --out "$out" --no-plot "$@"
