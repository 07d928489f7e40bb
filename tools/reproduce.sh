#!/usr/bin/env bash
# Main job: installs dependencies, builds, and reproduces the paper's Table 1
# (serial arm, Section 4.1) with the controller and the virtual plant as two
# processes talking the sim protocol over vcan0 -- natively where the kernel
# has vcan, otherwise inside a throwaway VM (tools/vm/with-vcan.sh). It says
# which path it took. Then the five-bar of Section 4.2 (in-process plant).
# Extra arguments go to `aslpd reproduce serial`
# (e.g. --rate-hz 8000, --disturbance 10). --in-process skips CAN entirely.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release -j"$(nproc)" --target aslpd
mkdir -p out
if [ "${1:-}" = "--in-process" ]; then
  shift
  echo "path: in-process plant (controller and serial-arm plant in one process)"
  build/release/tools/aslpd reproduce serial --out out/serial "$@"
  echo
  echo "five-bar (Section 4.2): in-process plant"
  exec build/release/tools/aslpd reproduce parallel --out out/parallel
fi
# One vCPU for the VM: the two processes run in lockstep, and with two vCPUs on a busy
# host every cross-vCPU wake-up waited for the guest's timer tick (a run that takes ~40 s
# alone timed out at 600 s next to a second VM; with one vCPU it took 112 s next to a build).
export ASLPD_VM_CPUS=${ASLPD_VM_CPUS:-1}
# The VM mounts the host read-only: share the output folder read-write.
out="$PWD/out/serial"
args=("$@")
for ((i = 0; i < ${#args[@]}; i++)); do
  if [ "${args[$i]}" = "--out" ] && [ $((i + 1)) -lt ${#args[@]} ]; then out=${args[$((i + 1))]}; fi
done
mkdir -p "$out"
out=$(cd "$out" && pwd -P)
has_out=0
for a in "$@"; do [ "$a" = "--out" ] && has_out=1; done
extra=()
[ "$has_out" = 1 ] || extra=(--out "$out")
ASLPD_VM_RW="$out${ASLPD_VM_RW:+:$ASLPD_VM_RW}" tools/vm/with-vcan.sh -- \
  tools/reproduce-vcan.sh "${extra[@]}" "$@"
# Section 4.2 next: the five-bar on the in-process plant (the sim protocol's virtual plant
# closes the five-bar in one assembly only; docs/fivebar.md). Under a second.
echo
echo "five-bar (Section 4.2): in-process plant"
exec build/release/tools/aslpd reproduce parallel --out "$PWD/out/parallel"
