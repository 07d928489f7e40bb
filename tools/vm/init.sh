#!/bin/busybox sh
# /init of the throwaway vcan VM (see tools/vm/with-vcan.sh, docs/vcan-vm.md).
# Runs as PID 1 inside a busybox-static initramfs. Its own messages go to the
# kernel console (ttyS2, a boot log on the host); the job's stdout/stderr go to
# ttyS0/ttyS1, which the host runner copies to its own stdout/stderr.
# The job's exit code is written to the control share (/ctl/rc); the runner
# returns it. Any failure before the job runs is written to /ctl/error.

/bin/busybox mkdir -p /sbin /usr/bin /usr/sbin /proc /sys /dev /tmp /ctl /host
/bin/busybox --install -s
export PATH=/bin:/sbin:/usr/bin:/usr/sbin

mount -t proc proc /proc
mount -t sysfs sysfs /sys
mount -t devtmpfs devtmpfs /dev
mount -t tmpfs tmpfs /tmp

CTL_OK=0
fail() {
  echo "aslpd-vm: FAILED: $*"
  if [ "$CTL_OK" = 1 ]; then echo "$*" > /ctl/error; sync; fi
  poweroff -f
  sleep 5
  exit 1
}

stage() { echo "aslpd-vm: $*"; }

# Load modules in the order the host computed from modules.dep.
stage "loading modules"
while read -r mod; do
  [ -n "$mod" ] || continue
  base=${mod##*/}; name=${base%.ko}
  # Already built in or loaded?
  if [ -d "/sys/module/$(echo "$name" | tr - _)" ]; then continue; fi
  out=$(insmod "/lib/modules/$mod" 2>&1) || fail "insmod $mod: $out"
done < /lib/modules/load-order

# The control share comes first: it holds the job and receives the result.
mount -t 9p -o trans=virtio,version=9p2000.L,msize=262144 ctl /ctl \
  || fail "cannot mount the control share over 9p (virtio-9p / 9pnet_virtio missing?)"
CTL_OK=1
[ -f /ctl/job.env ] || fail "no /ctl/job.env in the control share"
. /ctl/job.env   # sets JOB_CWD, JOB_RW_COUNT, JOB_RW_<i>, JOB_UID/GID (informational)

stage "creating vcan0"
ip link set lo up || fail "ip link set lo up"
ip link add dev vcan0 type vcan 2>/tmp/ip.err || fail "ip link add dev vcan0 type vcan: $(cat /tmp/ip.err)"
ip link set vcan0 up || fail "ip link set vcan0 up"

stage "mounting the host root read-only over 9p"
mount -t 9p -o trans=virtio,version=9p2000.L,msize=262144,cache=loose,ro hostroot /host \
  || fail "cannot mount the host root over 9p"
R=/host
mount -t proc proc $R/proc || fail "mount proc in chroot"
mount -t sysfs sysfs $R/sys || fail "mount sys in chroot"
mount -t devtmpfs devtmpfs $R/dev || fail "mount dev in chroot"
mkdir -p $R/dev/shm $R/dev/pts
mount -t tmpfs -o mode=1777 tmpfs $R/dev/shm || fail "mount /dev/shm"
mount -t devpts devpts $R/dev/pts 2>/dev/null
ln -sf /proc/self/fd $R/dev/fd
ln -sf /proc/self/fd/0 $R/dev/stdin
ln -sf /proc/self/fd/1 $R/dev/stdout
ln -sf /proc/self/fd/2 $R/dev/stderr
mount -t tmpfs -o mode=1777 tmpfs $R/tmp || fail "mount /tmp"
if [ -d $R/run ]; then mount -t tmpfs -o mode=755 tmpfs $R/run; fi

# Host directories shared read-write (ASLPD_VM_RW), mounted at their host path.
i=0
while [ "$i" -lt "${JOB_RW_COUNT:-0}" ]; do
  eval "d=\$JOB_RW_$i"
  mkdir -p "$R$d" 2>/dev/null
  mount -t 9p -o trans=virtio,version=9p2000.L,msize=262144,cache=mmap "rw$i" "$R$d" \
    || fail "cannot mount the read-write share $d"
  i=$((i + 1))
done

[ -d "$R$JOB_CWD" ] || fail "working directory $JOB_CWD does not exist in the VM"

# The job's output: through pipes (as on the host under ctest), copied to the
# serial ports by cat. Raw tty mode so bytes pass unchanged (no \n -> \r\n).
stty -F /dev/ttyS0 raw -echo 2>/dev/null
stty -F /dev/ttyS1 raw -echo 2>/dev/null
mkfifo /tmp/out /tmp/err
cat /tmp/out > /dev/ttyS0 &
P1=$!
cat /tmp/err > /dev/ttyS1 &
P2=$!

read -r up _ < /proc/uptime
echo "ASLPD-VM-READY uptime=$up"
echo "$up" > /ctl/ready
chroot $R /bin/sh /proc/1/root/ctl/job.sh > /tmp/out 2> /tmp/err < /dev/null
rc=$?
wait $P1 $P2
echo "$rc" > /ctl/rc
sync
stage "job exited with $rc, powering off"
poweroff -f
sleep 5
