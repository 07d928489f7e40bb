#!/usr/bin/env bash
# Installs the Debian 12 packages this project builds and tests with.
# Idempotent: packages already present are left alone. Needs root (or sudo).
set -euo pipefail
pkgs=(build-essential cmake g++ libeigen3-dev libgtest-dev googletest libgmock-dev
      libbenchmark-dev libcli11-dev libyaml-cpp-dev libinih-dev gnuplot-nox rt-tests clang-14 libclang-rt-14-dev
      can-utils)
# can-utils: candump records the CiA 402 HIL test's bus artefact (docs/decode.md); the VM
# deps below name it too, for cangen in the flood tests.
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  echo "install-deps: installing ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# HIL tests need a vcan0: natively, or in a throwaway VM (tools/vm/with-vcan.sh)
# whose kernel comes from Debian's archive with apt-get download.
"$(dirname "$0")/vm/install-vm-deps.sh"
if ! apt-cache depends linux-image-amd64 2>/dev/null | grep -q 'Depends: linux-image-[0-9]'; then
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  echo "install-deps: refreshing apt lists (the VM kernel package is resolved from them)"
  $SUDO apt-get update -qq
fi
