#!/usr/bin/env bash
# with-vcan.sh -- <command> [args...]
#
# Runs <command> with a working SocketCAN interface vcan0 and returns its exit code.
#  * natively when the host kernel has vcan (vcan0 exists and is up, or we may create it);
#  * otherwise inside a throwaway qemu VM that boots Debian's stock kernel with a
#    busybox-static initramfs, creates vcan0, mounts the host's root read-only over
#    9p and runs <command> there, in the same working directory, with the same PATH
#    and ASLPD_* environment. See docs/vcan-vm.md.
#
# Environment (all optional):
#   ASLPD_VCAN_MODE     auto (default) | native | vm
#   ASLPD_VM_CACHE      cache folder (default ${XDG_CACHE_HOME:-$HOME/.cache}/aslpd-vm)
#   ASLPD_VM_TIMEOUT    seconds for the whole VM run, boot included (default 600)
#   ASLPD_VM_MEM        guest memory (default 1024M)
#   ASLPD_VM_CPUS       guest vCPUs (default 2)
#   ASLPD_VM_KERNEL_PKG versioned kernel package (default: what linux-image-amd64 depends on)
#   ASLPD_VM_RW         colon-separated host directories to share read-write (same path in the VM)
#   ASLPD_VM_PASS_ENV   extra variable names to carry into the VM (space-separated)
#   ASLPD_VM_VERBOSE    1: copy the guest console (kernel + init messages) to stderr live
#   ASLPD_VM_QEMU       qemu binary (default qemu-system-x86_64)
#   ASLPD_VM_KVM        1: use KVM when /dev/kvm is writable (default 0: software emulation)
# The command sees ASLPD_VCAN_IFACE=vcan0 and ASLPD_VCAN_PATH=native|vm.
#
# Exit status: the command's own; 125 when the runner could not run it (it says why).
set -u
set -o pipefail

me="with-vcan"
say() { echo "$me: $*" >&2; }
die() { echo "$me: ERROR: $*" >&2; exit 125; }

if [ "${1:-}" = "--" ]; then shift; fi
[ $# -ge 1 ] || die "usage: tools/vm/with-vcan.sh -- <command> [args...]"

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
mode=${ASLPD_VCAN_MODE:-auto}
export ASLPD_VCAN_IFACE=vcan0

# ---------------------------------------------------------------- native path
vcan_up() {
  [ -d /sys/class/net/vcan0 ] || return 1
  local flags
  flags=$(cat /sys/class/net/vcan0/flags 2>/dev/null) || return 1
  (( flags & 1 ))   # IFF_UP
}

try_native() {
  if vcan_up; then return 0; fi
  local sudo=()
  if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then sudo=(sudo -n); else sudo=(false); fi
  fi
  command -v ip >/dev/null 2>&1 || return 1
  if [ ! -d /sys/class/net/vcan0 ]; then
    "${sudo[@]:-}" ip link add dev vcan0 type vcan >/dev/null 2>&1 || {
      command -v modprobe >/dev/null 2>&1 && "${sudo[@]:-}" modprobe vcan >/dev/null 2>&1 &&
        "${sudo[@]:-}" ip link add dev vcan0 type vcan >/dev/null 2>&1
    } || return 1
  fi
  "${sudo[@]:-}" ip link set vcan0 up >/dev/null 2>&1 || return 1
  vcan_up
}

# A second interface for the tests that need two (aslpd bus-emulator vcan0 vcan1); best
# effort: the tests of one interface never notice it, those of two say it is missing.
add_vcan1() {
  [ -d /sys/class/net/vcan1 ] && return 0
  local sudo=()
  if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then sudo=(sudo -n); else return 0; fi
  fi
  ${sudo[@]+"${sudo[@]}"} ip link add dev vcan1 type vcan >/dev/null 2>&1 &&
    ${sudo[@]+"${sudo[@]}"} ip link set vcan1 up >/dev/null 2>&1
  return 0
}

if [ "$mode" != vm ]; then
  if try_native; then
    add_vcan1
    say "native vcan0 on $(uname -r)"
    export ASLPD_VCAN_PATH=native
    exec "$@"
  fi
  [ "$mode" = native ] && die "ASLPD_VCAN_MODE=native but this kernel ($(uname -r)) has no usable vcan0 (need CONFIG_CAN_VCAN and permission to create it: ip link add dev vcan0 type vcan)"
fi

# -------------------------------------------------------------------- VM path
t_start=$(date +%s.%N)
qemu=${ASLPD_VM_QEMU:-qemu-system-x86_64}
missing=()
command -v "$qemu" >/dev/null 2>&1 || missing+=("$qemu (package qemu-system-x86)")
bb_list=$(/bin/busybox --list 2>/dev/null) || bb_list=""
grep -qx insmod <<< "$bb_list" || missing+=("/bin/busybox (package busybox-static)")
command -v cpio >/dev/null 2>&1 || missing+=("cpio")
command -v depmod >/dev/null 2>&1 || [ -x /sbin/depmod ] || missing+=("depmod (package kmod)")
command -v dpkg-deb >/dev/null 2>&1 || missing+=("dpkg-deb (package dpkg)")
command -v flock >/dev/null 2>&1 || missing+=("flock (package util-linux)")
if [ ${#missing[@]} -gt 0 ]; then
  die "no usable vcan0 on this kernel ($(uname -r)) and the VM cannot start; missing: ${missing[*]}. Run tools/vm/install-vm-deps.sh"
fi
# busybox must be static: it runs before any library exists in the VM.
if command -v file >/dev/null 2>&1 && file -L /bin/busybox | grep -q 'dynamically linked'; then
  die "/bin/busybox is dynamically linked; install busybox-static (tools/vm/install-vm-deps.sh)"
fi
PATH=$PATH:/sbin:/usr/sbin

cache=${ASLPD_VM_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/aslpd-vm}
mkdir -p "$cache" || die "cannot create the cache folder $cache"

# Resolve the versioned kernel package behind the linux-image-amd64 metapackage.
pkg=${ASLPD_VM_KERNEL_PKG:-}
if [ -z "$pkg" ]; then
  pkg=$(apt-cache depends linux-image-amd64 2>/dev/null | sed -n 's/^ *Depends: \(linux-image-[0-9].*-amd64\)$/\1/p' | head -1)
  if [ -z "$pkg" ]; then
    # Offline or no apt lists: reuse the newest cached kernel if there is one.
    pkg=$(ls -1 "$cache" 2>/dev/null | grep '^linux-image-.*-amd64$' | sort -V | tail -1)
    [ -n "$pkg" ] || die "cannot resolve the kernel package: 'apt-cache depends linux-image-amd64' names no linux-image-<version>-amd64 (run apt-get update; or set ASLPD_VM_KERNEL_PKG)"
    say "apt-cache could not resolve linux-image-amd64; using cached $pkg"
  fi
fi
kver=${pkg#linux-image-}
kdir=$cache/$pkg

modules_wanted="virtio_pci 9pnet_virtio 9p can can-raw can-dev vcan"
init_src=$here/init.sh
[ -f "$init_src" ] || die "missing $init_src"
key=$( { cat "$init_src" "${BASH_SOURCE[0]}"; echo "$modules_wanted"; cat /bin/busybox; } | sha256sum | cut -c1-16)
initrd=$kdir/initramfs-$key.cpio
vmlinuz=$kdir/vmlinuz
vmlinux=$kdir/vmlinux

build_artefacts() {
  # Runs under the cache lock.
  mkdir -p "$kdir" || die "cannot create $kdir"
  local deb
  deb=$(ls -1 "$kdir"/*.deb 2>/dev/null | head -1)
  if [ -z "$deb" ]; then
    say "downloading $pkg (apt-get download, once; cached in $kdir)"
    ( cd "$kdir" && apt-get download "$pkg" ) >"$kdir/download.log" 2>&1 \
      || die "apt-get download $pkg failed (missing package or no network): $(tail -3 "$kdir/download.log" | tr '\n' ' ')"
    deb=$(ls -1 "$kdir"/*.deb 2>/dev/null | head -1)
    [ -n "$deb" ] || die "apt-get download $pkg produced no .deb"
  fi
  local tmp
  tmp=$(mktemp -d "$kdir/build.XXXXXX") || die "mktemp in $kdir"
  say "unpacking $(basename "$deb") (dpkg-deb -x, not installed)"
  dpkg-deb -x "$deb" "$tmp/root" || die "dpkg-deb -x $deb failed"
  local kimg moddir
  kimg=$(ls -1 "$tmp"/root/boot/vmlinuz-* 2>/dev/null | head -1)
  [ -n "$kimg" ] || die "$pkg holds no /boot/vmlinuz-*"
  kver=${kimg##*/vmlinuz-}
  moddir=""
  for d in "$tmp/root/lib/modules/$kver" "$tmp/root/usr/lib/modules/$kver"; do
    [ -d "$d" ] && moddir=$d && break
  done
  [ -n "$moddir" ] || die "$pkg holds no lib/modules/$kver"
  local base=${moddir%/lib/modules/$kver}
  # The package ships no modules.dep: compute it.
  depmod -b "$base" "$kver" 2>"$tmp/depmod.log" || die "depmod -b failed: $(cat "$tmp/depmod.log")"
  [ -s "$moddir/modules.dep" ] || die "depmod produced no modules.dep"

  # Load order: for each wanted module, its dependencies (modules.dep lists the
  # transitive closure; modprobe loads it from the last entry to the first), then itself.
  local ir="$tmp/initramfs"
  mkdir -p "$ir/bin" "$ir/lib/modules"
  : > "$ir/lib/modules/load-order"
  local m line path deps seen=" "
  for m in $modules_wanted; do
    # module names may use - or _ interchangeably
    local re
    re=$(printf '%s' "$m" | sed 's/[-_]/[-_]/g')
    line=$(grep -E "(^|/)${re}\.ko(\.xz|\.zst|\.gz)?:" "$moddir/modules.dep" | head -1)
    if [ -z "$line" ]; then
      if grep -qE "(^|/)${re}\.ko" "$moddir/modules.builtin" 2>/dev/null; then continue; fi
      die "no such module '$m' in $pkg (neither a module nor built in)"
    fi
    path=${line%%:*}
    deps=$(printf '%s\n' ${line#*:} | sed '/^$/d' | tac)
    for p in $deps $path; do
      case "$seen" in *" $p "*) continue ;; esac
      seen="$seen$p "
      local out="$ir/lib/modules/${p%.xz}"; out=${out%.zst}; out=${out%.gz}
      mkdir -p "$(dirname "$out")"
      case "$p" in
        *.ko.xz) xz -dc "$moddir/$p" > "$out" || die "xz -d $p (install xz-utils)" ;;
        *.ko.zst) zstd -qdc "$moddir/$p" > "$out" || die "zstd -d $p (install zstd)" ;;
        *.ko.gz) gzip -dc "$moddir/$p" > "$out" || die "gzip -d $p" ;;
        *) cp "$moddir/$p" "$out" || die "cannot copy module $p" ;;
      esac
      echo "${out#"$ir/lib/modules/"}" >> "$ir/lib/modules/load-order"
    done
  done
  cp /bin/busybox "$ir/bin/busybox"
  cp "$init_src" "$ir/init"
  chmod 755 "$ir/init" "$ir/bin/busybox"
  ( cd "$ir" && find . | LC_ALL=C sort | cpio -o -H newc --quiet ) > "$tmp/initramfs.cpio" \
    || die "cpio failed"
  cp "$kimg" "$tmp/vmlinuz"
  # Booting the compressed bzImage costs ~3 s of xz decompression under software
  # emulation. A kernel with CONFIG_PVH=y boots straight from its uncompressed ELF
  # (qemu -kernel vmlinux), so unpack the payload once here.
  rm -f "$vmlinux"
  if grep -qx 'CONFIG_PVH=y' "$tmp/root/boot/config-$kver" 2>/dev/null; then
    local off
    for off in $(LC_ALL=C grep -obUaP '\xfd7zXZ\x00' "$kimg" | cut -d: -f1); do
      tail -c +$((off + 1)) "$kimg" | xz -dc > "$tmp/vmlinux" 2>/dev/null
      if [ "$(head -c 4 "$tmp/vmlinux" | od -An -c | tr -d ' ')" = '177ELF' ]; then
        mv -f "$tmp/vmlinux" "$vmlinux"; break
      fi
    done
    for off in $(LC_ALL=C grep -obUaP '\x28\xb5\x2f\xfd' "$kimg" | cut -d: -f1); do
      [ -s "$vmlinux" ] && break
      tail -c +$((off + 1)) "$kimg" | zstd -qdc > "$tmp/vmlinux" 2>/dev/null
      if [ "$(head -c 4 "$tmp/vmlinux" | od -An -c | tr -d ' ')" = '177ELF' ]; then
        mv -f "$tmp/vmlinux" "$vmlinux"; break
      fi
    done
  fi
  mv -f "$tmp/vmlinuz" "$vmlinuz"
  mv -f "$tmp/initramfs.cpio" "$initrd"
  cp "$ir/lib/modules/load-order" "$kdir/load-order-$key"
  rm -rf "$tmp"
  # Old initramfs images of other init versions are dropped; the .deb stays for rebuilds.
  find "$kdir" -maxdepth 1 \( \( -name "initramfs-*.cpio" ! -name "initramfs-$key.cpio" \) -o \( -name "load-order-*" ! -name "load-order-$key" \) \) -delete
  say "built $(basename "$initrd") for $kver: $(tr '\n' ' ' < "$kdir/load-order-$key")"
}

if [ ! -s "$initrd" ] || [ ! -s "$vmlinuz" ]; then
  exec 9>"$cache/.lock"
  flock 9 || die "cannot lock $cache/.lock"
  if [ ! -s "$initrd" ] || [ ! -s "$vmlinuz" ]; then build_artefacts; fi
  exec 9>&-
fi

# ---- the job: a control share with job.env (for init) and job.sh (run in the chroot)
ctl=$(mktemp -d "${TMPDIR:-/tmp}/aslpd-vm.XXXXXX") || die "mktemp failed"
qpid=""
cleanup() {
  [ -n "$qpid" ] && kill "$qpid" 2>/dev/null
  rm -rf "$ctl"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

q() { local s=${1//\'/\'\\\'\'}; printf "'%s'" "$s"; }

cwd=$(pwd -P)
rw_dirs=()
IFS=: read -r -a rw_raw <<< "${ASLPD_VM_RW:-}"
for d in "${rw_raw[@]}"; do
  [ -n "$d" ] || continue
  [ -d "$d" ] || die "ASLPD_VM_RW: $d is not a directory"
  rw_dirs+=("$(cd "$d" && pwd -P)")
done
# The VM gets a fresh tmpfs on /tmp. A job that lives under the host's /tmp
# (a clone there, a build dir there) would not find itself: share the host's
# /tmp read-write instead, so the VM sees exactly what a native run would.
cmd_path=$(command -v "$1" 2>/dev/null || true)
case "$cwd/ $cmd_path" in
  /tmp/*|*" /tmp/"*)
    tmp_shared=0
    for d in "${rw_dirs[@]}"; do [ "$d" = /tmp ] && tmp_shared=1; done
    if [ "$tmp_shared" = 0 ]; then
      rw_dirs+=("/tmp")
      say "the job lives under /tmp: sharing the host's /tmp read-write"
    fi ;;
esac
{
  echo "JOB_CWD=$(q "$cwd")"
  n=0
  for d in "${rw_dirs[@]}"; do
    echo "JOB_RW_$n=$(q "$d")"
    n=$((n + 1))
  done
  echo "JOB_RW_COUNT=$n"
} > "$ctl/job.env"

{
  echo "# generated by tools/vm/with-vcan.sh"
  pass="PATH HOME USER LOGNAME LANG LANGUAGE TZ TERM ${ASLPD_VM_PASS_ENV:-}"
  while IFS= read -r name; do pass="$pass $name"; done < <(compgen -e | grep -E '^(ASLPD_|GTEST_|LC_)')
  for name in $pass; do
    [ -n "${!name+x}" ] || continue
    echo "export $name=$(q "${!name}")"
  done
  echo "export ASLPD_VCAN_PATH=vm"
  # vcan1 next to vcan0 (init.sh made vcan0), with the initramfs's static busybox: the
  # host's own ip may not be on PATH in the chroot. Harmless for the one-interface tests.
  echo "/proc/1/root/bin/busybox ip link add dev vcan1 type vcan 2>/dev/null && /proc/1/root/bin/busybox ip link set vcan1 up"
  echo "export ASLPD_VCAN_IFACE=vcan0"
  echo "cd $(q "$cwd") || { echo 'with-vcan (vm): cannot cd to $cwd' >&2; exit 125; }"
  printf 'exec'
  for a in "$@"; do printf ' %s' "$(q "$a")"; done
  echo
} > "$ctl/job.sh"

mkfifo "$ctl/out" "$ctl/err" "$ctl/console" || die "mkfifo failed"
verbose=${ASLPD_VM_VERBOSE:-0}
cat "$ctl/out" &
p_out=$!
cat "$ctl/err" >&2 &
p_err=$!
(
  while IFS= read -r line; do
    line=${line%$'\r'}
    printf '%s\n' "$line" >> "$ctl/boot.log"
    case "$line" in ASLPD-VM-READY*) date +%s.%N > "$ctl/ready.host" ;; esac
    [ "$verbose" = 1 ] && printf '[vm] %s\n' "$line" >&2
  done < "$ctl/console"
) &
p_con=$!

rw_args=()
for ((i = 0; i < ${#rw_dirs[@]}; i++)); do
  rw_args+=(-virtfs "local,path=${rw_dirs[$i]},mount_tag=rw$i,security_model=none,multidevs=remap")
done

# Software emulation (TCG) by default, KVM only when asked for (ASLPD_VM_KVM=1): on the
# nested-virtualisation hosts we run on, /dev/kvm can be there and writable while KVM cannot
# run this guest ("KVM internal error. Suberror: 1 ... emulation failure" on a lock
# cmpxchg16b early in boot, 2026-12-17); qemu then stalls without exiting, and every HIL
# test would wait for ASLPD_VM_TIMEOUT. All timings in docs/ are TCG.
accel=(-accel tcg)
if [ "${ASLPD_VM_KVM:-0}" = 1 ] && [ -w /dev/kvm ]; then accel=(-accel kvm -accel tcg); fi
cmdline="console=ttyS2 quiet loglevel=3 panic=-1 rdinit=/init mitigations=off random.trust_cpu=on i8042.noaux i8042.nopnp i8042.nokbd tsc=reliable no_timer_check"
[ "$verbose" = 1 ] && cmdline=${cmdline/ quiet loglevel=3/ loglevel=7}

kernel=$vmlinuz
if [ -s "$vmlinux" ] && [ "${ASLPD_VM_PVH:-1}" = 1 ]; then kernel=$vmlinux; fi
timeout_s=${ASLPD_VM_TIMEOUT:-600}
timeout -s TERM "$timeout_s" "$qemu" "${accel[@]}" -M pc -cpu max -m "${ASLPD_VM_MEM:-1024M}" -smp "${ASLPD_VM_CPUS:-2}" \
  -nodefaults -no-user-config -display none -monitor none -no-reboot \
  -kernel "$kernel" -initrd "$initrd" -append "$cmdline" \
  -serial "file:$ctl/out" -serial "file:$ctl/err" -serial "file:$ctl/console" \
  -virtfs "local,path=/,mount_tag=hostroot,security_model=none,readonly=on,multidevs=remap" \
  -virtfs "local,path=$ctl,mount_tag=ctl,security_model=none,multidevs=remap" \
  "${rw_args[@]}" \
  </dev/null >"$ctl/qemu.log" 2>&1 &
qpid=$!

wait "$qpid"
qrc=$?
qpid=""
timed_out=0
[ "$qrc" -eq 124 ] && timed_out=1
# Release the FIFO readers if qemu never opened a FIFO (e.g. it failed at start):
# an O_RDWR open never blocks, and closing it gives a waiting reader its EOF.
for f in out err console; do exec 3<>"$ctl/$f"; exec 3>&-; done
wait "$p_out" "$p_err" "$p_con" 2>/dev/null
t_end=$(date +%s.%N)

if [ -f "$ctl/ready.host" ]; then
  boot=$(awk -v a="$t_start" -v b="$(cat "$ctl/ready.host")" 'BEGIN{printf "%.2f", b-a}')
else
  boot="?"
fi
total=$(awk -v a="$t_start" -v b="$t_end" 'BEGIN{printf "%.2f", b-a}')

if [ -f "$ctl/rc" ]; then
  rc=$(cat "$ctl/rc")
  say "vm: kernel $kver (qemu, $( [ "${accel[1]}" = kvm ] && echo kvm || echo tcg)), vcan0 ready after ${boot} s, total ${total} s, exit $rc"
  exit "$rc"
fi

# No result: say why.
why=""
if [ "$timed_out" = 1 ]; then
  why="timeout: no result after ${timeout_s} s (ASLPD_VM_TIMEOUT)"
elif [ -f "$ctl/error" ]; then
  why="VM init failed: $(cat "$ctl/error")"
elif grep -q '^aslpd-vm: FAILED:' "$ctl/boot.log" 2>/dev/null; then
  why="VM init failed: $(grep '^aslpd-vm: FAILED:' "$ctl/boot.log" | head -1 | sed 's/^aslpd-vm: FAILED: //')"
elif [ "$qrc" -ne 0 ]; then
  why="qemu exited with $qrc: $(tail -5 "$ctl/qemu.log" | tr '\n' ' ')"
else
  why="the VM stopped without a result (kernel panic or init died)"
fi
say "ERROR: $why"
if [ -s "$ctl/boot.log" ]; then
  say "last lines of the guest console:"
  tail -20 "$ctl/boot.log" | sed 's/^/  | /' >&2
fi
exit 125
