#!/usr/bin/env bash
# Test job: installs dependencies, builds everything with warnings as errors,
# and runs the whole suite (labels: unit, closedloop, and hil where present).
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release -j"$(nproc)"
ctest --preset release -j"$(nproc)" "$@"
