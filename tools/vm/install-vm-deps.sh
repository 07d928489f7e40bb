#!/bin/sh
# Install what tools/vm/with-vcan.sh needs (Debian/Ubuntu, apt-get). Idempotent:
# packages already installed are left alone, and apt-get update runs only when
# something is missing.
#
#   qemu-system-x86  the emulator (software emulation; KVM is used only if /dev/kvm works)
#   busybox-static   the initramfs userland (sh, mount, insmod, ip, chroot, poweroff)
#   kmod             depmod -b, to compute module dependencies of the unpacked kernel
#   cpio             to pack the initramfs
#   xz-utils zstd    to decompress .ko.xz / .ko.zst modules at build time
#   iproute2         `ip link add ... type vcan` on hosts that have vcan natively
#   can-utils        cangen/candump for manual checks and the HIL flood tests
set -eu
pkgs="qemu-system-x86 busybox-static kmod cpio xz-utils zstd iproute2 can-utils"
missing=""
for p in $pkgs; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing="$missing $p"
  fi
done
if [ -z "$missing" ]; then
  echo "install-vm-deps: all present ($pkgs)"
  exit 0
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-vm-deps: installing:$missing"
$SUDO apt-get update
# shellcheck disable=SC2086
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends $missing
