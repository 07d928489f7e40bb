#!/usr/bin/env bash
# Main job: installs dependencies, builds, and reproduces the paper's Table 1
# (serial arm, Section 4.1). Extra arguments go to `aslpd reproduce serial`
# (e.g. --out DIR, --rate-hz 8000, --disturbance 10).
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release -j"$(nproc)" --target aslpd
echo "path: in-process plant (controller and serial-arm plant in one process)"
exec build/release/tools/aslpd reproduce serial --out out/serial "$@"
