#!/usr/bin/env bash
# Test job: installs dependencies, builds everything with warnings as errors,
# and runs the whole suite: the unit, closed-loop, config, profile, CiA 402 and
# fuzz-replay tests natively (-j nproc), then the HIL tests (label hil) over a
# real vcan0 -- natively where the kernel has vcan, else all of them inside ONE
# throwaway VM (tools/hil.sh: one boot for the suite, not one per test).
# Extra arguments go to both ctest runs (e.g. -R Cia402, --repeat until-fail:5).
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release -j"$(nproc)"
rc=0
ctest --preset release -j"$(nproc)" -LE hil "$@" || rc=$?
tools/hil.sh release "$@" || rc=$?
exit $rc
