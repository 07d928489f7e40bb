#!/usr/bin/env bash
# Runs inside a context with a vcan0 (tools/vm/with-vcan.sh provides one):
# starts the virtual plant process, runs the serial reproduction against it
# over CAN, stops the plant. Arguments go to `aslpd reproduce serial`.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=build/release/tools/aslpd
iface=${ASLPD_VCAN_IFACE:-vcan0}
"$bin" plant --iface "$iface" --robot serial &
plant=$!
trap 'kill "$plant" 2>/dev/null; wait "$plant" 2>/dev/null || true' EXIT
echo "path: controller process + virtual plant process (pid $plant) over $iface (${ASLPD_VCAN_PATH:-native})"
"$bin" reproduce serial --backend sim-can --iface "$iface" "$@"
