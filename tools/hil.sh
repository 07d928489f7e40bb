#!/usr/bin/env bash
# The HIL suite (ctest label hil) of one build preset, in one go:
#
#   tools/hil.sh [preset] [ctest args...]        (preset: release (default), asan, tsan)
#
# Natively where the kernel has vcan; otherwise the whole `ctest -L hil` runs inside ONE
# throwaway VM (tools/vm/with-vcan.sh): one boot for the suite instead of one per test.
# Inside the VM each test's own with-vcan.sh finds vcan0 up and takes its native path,
# so a single test still runs alone with `ctest -L hil -R NAME` (it then boots its own VM).
# The VM sees the host read-only except the build tree, where ctest writes its logs and
# the tests their artefacts. Extra arguments go to ctest (e.g. --repeat until-fail:20,
# --output-log FILE with FILE inside the build tree).
# Environment: HIL_VM_TIMEOUT (seconds for the whole suite, default 3600), the
# ASLPD_VM_* knobs of with-vcan.sh; ASAN_/UBSAN_/TSAN_OPTIONS are carried into the VM.
# One vCPU by default (ASLPD_VM_CPUS=1), as tools/reproduce.sh: the tests' process pairs run
# in lockstep, and with two vCPUs every wake-up of the other process is a cross-vCPU kick
# that waits for a host thread; next to `stress-ng --cpu 1` that made hil.sim_can's Table 1
# run take more than 10 minutes instead of ~80 s.
set -euo pipefail
cd "$(dirname "$0")/.."
preset=${1:-release}
shift || true
build=$PWD/build/$preset
[ -d "$build" ] || { echo "hil: no build tree $build (configure and build the preset first)" >&2; exit 2; }
t0=$(date +%s)
rc=0
ASLPD_VM_RW="$build${ASLPD_VM_RW:+:$ASLPD_VM_RW}" \
  ASLPD_VM_TIMEOUT=${HIL_VM_TIMEOUT:-3600} ASLPD_VM_MEM=${ASLPD_VM_MEM:-2048M} \
  ASLPD_VM_CPUS=${ASLPD_VM_CPUS:-1} \
  ASLPD_VM_PASS_ENV="${ASLPD_VM_PASS_ENV:-} ASAN_OPTIONS UBSAN_OPTIONS TSAN_OPTIONS" \
  tools/vm/with-vcan.sh -- ctest --preset "$preset" -L hil "$@" || rc=$?
echo "hil: $preset suite took $(($(date +%s) - t0)) s, exit $rc"
exit $rc
