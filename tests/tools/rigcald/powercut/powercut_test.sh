#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Power-cut test: rigcald runs in a qemu guest (Debian's kernel, a busybox
# initramfs) on the virtual rig, storing epochs and calibrations onto an ext4
# virtio disk with an interval trigger fast enough that a write is nearly
# always in flight. At a random moment after the first stored epoch the guest
# is stopped dead (kill -9 of qemu: nothing in the guest's page cache reaches
# the disk, as in a power cut). The next boot on the same disk lets ext4
# replay its journal, runs `e2fsck -fn`, and checks every stored epoch and
# result.json (guest_init.sh, powercut_epoch_check); the host compares that
# with what rigcald reported as stored before the cut.
#
# usage: powercut_test.sh RIGCALD CHECKER SHIM CACHE_DIR [--cuts N] [--seed S]
#                         [--skip-directory-fsync]
#   --skip-directory-fsync   the test-only switch: the guest preloads SHIM, so
#                            fsync() of a directory does nothing; the run then
#                            passes only when it finds a lost or broken epoch
#                            (the test can fail).
# Exit 0 pass, 1 fail, 77 skipped (qemu, the kernel package or e2fsprogs
# missing here).
set -euo pipefail
rigcald=$(realpath "$1")
checker=$(realpath "$2")
shim=$(realpath "$3")
cache=$4
shift 4
cuts=20 seed=$(( $(date +%s) % 100000 )) skip_fsync=0
while [ $# -gt 0 ]; do
  case "$1" in
    --cuts) cuts=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    --skip-directory-fsync) skip_fsync=1; shift ;;
    *) echo "powercut_test.sh: unknown argument $1"; exit 2 ;;
  esac
done
here=$(cd "$(dirname "$0")" && pwd)
skip() { echo "SKIP: $*"; exit 77; }
trap 'echo "FAIL: powercut_test.sh:$LINENO: a command failed"' ERR
fail() { echo "FAIL: $*"; exit 1; }

source "$here/../../../testing/qemu/guest_kernel.sh"
require_qemu_guest_tools mkfs.ext4 e2fsck
e2fsck=$(command -v e2fsck)

mkdir -p "$cache"
cache=$(realpath "$cache")
# --- kernel: Debian's current linux-image-amd64, cached ----------------------
# ext4 and virtio-blk are modules in Debian's kernel; they come from the
# package like vivid's do in the capture test.
fetch_guest_kernel "$cache" \
  './lib/modules/*/kernel/fs/ext4/*' './lib/modules/*/kernel/fs/jbd2/*' \
  './lib/modules/*/kernel/fs/mbcache*' './lib/modules/*/kernel/lib/crc16*' \
  './lib/modules/*/kernel/crypto/crc32c*' './lib/modules/*/kernel/drivers/block/virtio_blk*' \
  './lib/modules/*/kernel/drivers/virtio/*'
vmlinuz=$(ls "$cache"/kernel/boot/vmlinuz-* | head -1)
modules=$(ls -d "$cache"/kernel/lib/modules/*/kernel)
# The kernel uncompressed: qemu starts an ELF vmlinux with a PVH entry note
# directly, where a bzImage first runs the BIOS's boot path and decompresses
# itself under TCG (about 20 s of each boot on this machine). Debian's
# bzImage holds an xz stream; without one, the bzImage boots as it is.
if [ ! -s "$cache/kernel/vmlinux" ]; then
  offset=$(LC_ALL=C grep -obUaP '\xfd7zXZ\x00' "$vmlinuz" | head -1 | cut -d: -f1 || true)
  if [ -n "$offset" ] && tail -c +$((offset + 1)) "$vmlinuz" | xz -dc > "$cache/kernel/vmlinux.tmp" 2>/dev/null ||
     [ -s "$cache/kernel/vmlinux.tmp" ]; then
    mv "$cache/kernel/vmlinux.tmp" "$cache/kernel/vmlinux"
  fi
  rm -f "$cache/kernel/vmlinux.tmp"
fi
kernel=$vmlinuz
if [ -s "$cache/kernel/vmlinux" ] && readelf -n "$cache/kernel/vmlinux" 2>/dev/null | grep 0x00000012 >/dev/null; then
  kernel=$cache/kernel/vmlinux
fi

# --- the guest: a small initramfs that loads the modules and switches to a
# read-only ext4 root image holding busybox, e2fsck, rigcald, the checker and
# their libraries (an initramfs of rigcald's ~200 MB of libraries takes TCG
# far longer to unpack than pages take to read from a disk).
work=$(mktemp -d)
qemu_pid=
trap '[ -n "$qemu_pid" ] && kill -9 $qemu_pid 2>/dev/null; rm -rf "$work"' EXIT
initramfs=$work/initramfs
mkdir -p "$initramfs"/{bin,modules,proc,sys,dev,newroot}
cp "$busybox" "$initramfs/bin/busybox"
for applet in sh mount insmod sleep switch_root echo poweroff; do ln -s busybox "$initramfs/bin/$applet"; done
copy_kernel_modules "$modules" "$initramfs/modules" crc32c_generic crc16 mbcache jbd2 ext4 \
  virtio_ring virtio virtio_pci_modern_dev virtio_pci_legacy_dev virtio_pci virtio_blk
cat > "$initramfs/init" <<'INIT'
#!/bin/sh
export PATH=/bin
mount -t proc proc /proc
mount -t sysfs sysfs /sys
mount -t devtmpfs devtmpfs /dev
for m in crc32c_generic crc16 mbcache jbd2 ext4 virtio_ring virtio virtio_pci_modern_dev \
         virtio_pci_legacy_dev virtio_pci virtio_blk; do
  insmod /modules/$m.ko || echo "PC-FAIL insmod $m"
done
for i in 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20; do
  [ -b /dev/vdb ] && [ -b /dev/vda ] && break
  sleep 0.25
done
mount -t ext4 -o ro /dev/vdb /newroot || { echo "PC-FAIL cannot mount the root image"; poweroff -f; }
mount --move /dev /newroot/dev
mount --move /proc /newroot/proc
mount --move /sys /newroot/sys
exec switch_root /newroot /init
INIT
chmod +x "$initramfs/init"
(cd "$initramfs" && find . | cpio -o -H newc --quiet | gzip -1) > "$work/initrd.gz"

root=$work/root
mkdir -p "$root"/{bin,sbin,rigcal,proc,sys,dev,tmp,data}
cp "$busybox" "$root/bin/busybox"
for applet in sh mount umount sleep poweroff grep cat echo mkdir ls sed; do
  ln -s busybox "$root/bin/$applet"
done
strip_to() { if command -v strip >/dev/null; then strip -o "$2" "$1"; else cp "$1" "$2"; fi; }
strip_to "$rigcald" "$root/rigcal/rigcald"
strip_to "$checker" "$root/rigcal/powercut_epoch_check"
cp "$shim" "$root/rigcal/skip_directory_fsync.so"
cp "$e2fsck" "$root/sbin/e2fsck"
for binary in "$rigcald" "$checker" "$shim" "$e2fsck"; do
  for lib in $(ldd "$binary" 2>/dev/null | grep -o '/[^ ]*'); do
    [ -e "$root$lib" ] && continue
    mkdir -p "$root$(dirname "$lib")"
    cp -L "$lib" "$root$lib"
  done
done
cp "$here/guest_init.sh" "$root/init"
chmod +x "$root/init"
rootfs=$work/rootfs.img
truncate -s $(( $(du -sm "$root" | cut -f1) + 64 ))M "$rootfs"
mkfs.ext4 -q -F -d "$root" "$rootfs"

# --- the disk: ext4 with its default journal (data=ordered) -----------------
disk=$work/disk.img
truncate -s 256M "$disk"
mkfs.ext4 -q -F -E lazy_itable_init=0,lazy_journal_init=0 "$disk"

# --- boots and cuts -----------------------------------------------------------
logs=$cache/last-run
rm -rf "$logs" && mkdir -p "$logs"
RANDOM=$seed
echo "power-cut test: $cuts cuts, seed $seed$([ $skip_fsync = 1 ] && echo ', directory fsync skipped'); guest consoles in $logs"

# boot K [last]: starts the guest in the background; its console goes to $logs/boot-K.log
boot() {
  local append="console=ttyS0 panic=-1 quiet loglevel=3 no_timer_check rigcal_boot=$1"
  [ "${2:-}" = last ] && append="$append rigcal_last=1"
  # On-board calibrations on the boots that wait for one (boot 0, the last
  # cut's); with fewer than 6 cuts nothing waits, and every boot calibrates.
  if [ $cuts -lt 6 ] || [ "$1" -eq 0 ] || [ "$1" -eq $((cuts - 1)) ]; then
    append="$append rigcal_calibrate=1"
  fi
  [ $skip_fsync = 1 ] && append="$append rigcal_skip_directory_fsync=1"
  : > "$logs/boot-$1.log"
  # -cpu qemu64: the x86-64 baseline that rigcald is built for; TCG runs it
  # about twice as fast as `max`, whose AVX it emulates.
  qemu-system-x86_64 -accel tcg -cpu qemu64 -smp 2 -m 2048 -nographic -no-reboot \
    -kernel "$kernel" -initrd "$work/initrd.gz" \
    -drive "file=$disk,if=virtio,format=raw,cache=writeback" \
    -drive "file=$rootfs,if=virtio,format=raw,readonly=on" -nic none \
    -append "$append" >> "$logs/boot-$1.log" 2>&1 < /dev/null &
  qemu_pid=$!
}
# wait_for K REGEX SECONDS: true once the console of boot K has a line matching
wait_for() {
  local deadline=$(( $(date +%s) + $3 ))
  while ! grep -aqE "$2" "$logs/boot-$1.log"; do
    kill -0 $qemu_pid 2>/dev/null || return 1
    [ "$(date +%s)" -lt "$deadline" ] || return 1
    sleep 0.05
  done
}
stop_dead() { kill -9 $qemu_pid 2>/dev/null || true; wait $qemu_pid 2>/dev/null || true; qemu_pid=; }

# rigcald's lines: "epoch e0003: storing 3 files" before the write, "epoch
# e0003 (interval): 2 cameras" once it is whole on disk.
stored_re='epoch e[0-9]+ \([a-z]+\): '
storing_re='epoch e[0-9]+: storing '
# The on-board calibrator's: "calibration: writing ..." before result.json and
# the files beside it are replaced, "calibration: .../result.json replaced"
# once result.json is (renamed, its folder synced).
writing_re='calibration: writing '
replaced_re='calibration: [^ ]*result.json replaced'
# count K REGEX: lines of boot K's console matching
count() { grep -acE "$2" "$logs/boot-$1.log" || true; }
# wait_for_count K REGEX N SECONDS: true once boot K's console has N such lines
wait_for_count() {
  local deadline=$(( $(date +%s) + $4 ))
  while [ "$(count $1 "$2")" -lt "$3" ]; do
    kill -0 $qemu_pid 2>/dev/null || return 1
    grep -aq 'calibration failed' "$logs/boot-$1.log" && return 1
    [ "$(date +%s)" -lt "$deadline" ] || return 1
    sleep 0.05
  done
}
# seconds K REGEX: the guest's clock (s of the day) on boot K's first line matching
seconds() {
  tr -d '\r' < "$logs/boot-$1.log" | grep -aE -m1 "$2" |
    awk '{ split($2, t, ":"); printf "%.3f", t[1] * 3600 + t[2] * 60 + t[3] }'
}
# How long replacing result.json takes in the guest (ms): with 6 cuts or more,
# boot 0 waits for one on-board calibration to be written (the result.json
# later boots replace) and measures it; the last cut is then timed into that
# window of its boot's first calibration (each such wait costs about 30 s of
# TCG, so one).
write_ms=
failures=()
epochs_checked=0 reported=0 during_write=0 during_calibration=0 during_result_write=0
results_checked=0 lost=0 broken=0
start=$(date +%s)
for (( k = 0; k <= cuts; k++ )); do
  last=; [ $k -eq $cuts ] && last=last
  for attempt in 1 2; do
    t0=$(date +%s.%N)
    boot $k $last
    if wait_for $k 'PC-(RUNNING|DONE|FAIL)' 300; then break; fi
    stop_dead
    grep -aq "Kernel panic" "$logs/boot-$k.log" && [ $attempt = 1 ] &&
      { echo "boot $k: the guest kernel panicked before /init; booting once more"; continue; }
    tail -30 "$logs/boot-$k.log"
    fail "boot $k: the guest did not get to run rigcald"
  done
  log=$logs/boot-$k.log
  grep -aq 'PC-FAIL' "$log" && { stop_dead; tail -30 "$log"; fail "boot $k: $(grep -ao -m1 'PC-FAIL.*' "$log")"; }
  if [ -z "$last" ]; then
    # The cut: a random moment 0.2 to 6 s after the first epoch is stored.
    t_running=$(date +%s.%N)
    wait_for $k "$stored_re" 300 || { stop_dead; tail -30 "$log"; fail "boot $k: no epoch was stored"; }
    t_stored=$(date +%s.%N)
    delay=$(( 200 + RANDOM % 5800 ))
    if [ $k -eq 0 ] && [ $cuts -ge 6 ]; then
      wait_for_count $k "$replaced_re" 1 600 ||
        { stop_dead; tail -30 "$log"; fail "boot $k: no on-board calibration was written"; }
      write_ms=$(awk -v a="$(seconds $k "$writing_re")" -v b="$(seconds $k "$replaced_re")" \
        'BEGIN { d = (b - a) * 1000; printf "%d", d < 1 ? 1 : d }')
      echo "boot $k: an on-board calibration replaced result.json in $write_ms ms"
    elif [ -n "$write_ms" ] && [ $k -eq $((cuts - 1)) ]; then
      # A cut while result.json is being replaced.
      wait_for_count $k "$writing_re" 1 600 ||
        { stop_dead; tail -30 "$log"; fail "boot $k: no on-board calibration began to write"; }
      delay=$(( RANDOM % write_ms ))
    fi
    sleep "$(printf '%d.%03d' $((delay / 1000)) $((delay % 1000)))"
    stop_dead
  else
    wait_for $k 'PC-DONE' 300 || { stop_dead; tail -30 "$log"; fail "the last boot did not finish its checks"; }
    wait $qemu_pid 2>/dev/null || true
    qemu_pid=
  fi
  tr -d '\r' < "$log" > "$log.txt"
  # What the previous boot's cut left, as this boot found it.
  if [ $k -gt 0 ]; then
    prev=$logs/boot-$((k - 1)).log.txt
    fsck=$(grep -a -m1 '^PC-FSCK' "$log.txt" | cut -d' ' -f2 || true)
    [ "$fsck" = 0 ] || failures+=("cut $k: e2fsck -fn exited ${fsck:-?} after the journal replay")
    # rigcald writes to the same console: a guest line may be joined to one of its.
    session=$(grep -ao -m1 'PC-SESSION [^ ]*' "$prev" | cut -d' ' -f2 || true)
    [ -n "$session" ] || failures+=("boot $((k - 1)): the guest never named its session")
    while read -r id; do
      reported=$((reported + 1))
      grep -aq "^PC-EPOCH $session/$id ok" "$log.txt" ||
        { lost=$((lost + 1)); failures+=("cut $k: epoch $session/$id was reported stored and is not there whole"); }
    done < <(grep -aoE "$stored_re" "$prev" | grep -oE 'e[0-9]+')
    epochs_checked=$((epochs_checked + $(grep -ac "^PC-EPOCH $session/" "$log.txt" || true)))
    while read -r line; do
      broken=$((broken + 1)); failures+=("cut $k: $line")
    done < <(grep -a '^PC-EPOCH .* BAD' "$log.txt")
    grep -aq '^PC-RESULT BAD' "$log.txt" && failures+=("cut $k: $(grep -a -m1 '^PC-RESULT' "$log.txt")")
    if grep -aq '^PC-RESULT ok' "$log.txt"; then
      results_checked=$((results_checked + 1))
    elif [ -n "$write_ms" ]; then
      # Boot 0 wrote one whole: from then on a replacement leaves the old or the new.
      failures+=("cut $k: $(grep -a -m1 '^PC-RESULT' "$log.txt" || echo 'no PC-RESULT line'), after boot 0 wrote result.json")
    fi
    # A cut during a write: the last epoch rigcald began to store is not one it finished.
    last_storing=$(grep -aoE "$storing_re" "$prev" | grep -oE 'e[0-9]+' | tail -1 || true)
    if [ -n "$last_storing" ] && ! grep -aqE "epoch $last_storing \(" "$prev"; then
      during_write=$((during_write + 1))
    fi
    if [ "$(grep -ac 'calibration: starting' "$prev" || true)" -gt "$(grep -acE 'calibration (written|failed)' "$prev" || true)" ]; then
      during_calibration=$((during_calibration + 1))
    fi
    if [ "$(grep -acE "$writing_re" "$prev" || true)" -gt "$(grep -acE "$replaced_re" "$prev" || true)" ]; then
      during_result_write=$((during_result_write + 1))
    fi
    # Temporaries the cut left must be gone once rigcald has restarted.
    if [ -z "$last" ]; then
      while read -r temp; do
        grep -aq "PC-TEMP-AFTER-RESTART $temp\$" "$log.txt" &&
          failures+=("boot $k: the temporary $temp survived rigcald's restart")
      done < <(grep -a '^PC-TEMP ' "$log.txt" | cut -d' ' -f2)
    fi
  fi
  timing=
  [ -z "$last" ] && timing=$(awk -v a="$t0" -v b="$t_running" -v c="$t_stored" -v d="$delay" \
    'BEGIN { printf ", rigcald running after %.1f s, first epoch after %.1f s more, cut %d ms later", b - a, c - b, d }')
  echo "boot $k: $(grep -a -m1 '^PC-CHECKED' "$log.txt" | cut -d' ' -f2-)$timing"
done
total=$(grep -a '^PC-CHECKED' "$logs/boot-$cuts.log.txt" | cut -d' ' -f2 || true)
echo "powercut: $cuts cuts in $(( $(date +%s) - start )) s: $epochs_checked epochs checked after their cut" \
     "($reported reported stored, $total on the disk at the end), $during_write cuts during an epoch write," \
     "$during_calibration during a calibration, $during_result_write while result.json was being replaced," \
     "result.json checked whole after $results_checked cuts;" \
     "$lost lost, $broken broken"
if [ $skip_fsync = 1 ]; then
  [ ${#failures[@]} -gt 0 ] || fail "with directory fsync skipped, no cut lost or broke an epoch: the test cannot tell"
  printf '  %s\n' "${failures[@]:0:5}"
  echo "PASS: with directory fsync skipped the test finds ${#failures[@]} problem(s)"
  exit 0
fi
if [ ${#failures[@]} -gt 0 ]; then
  printf '  %s\n' "${failures[@]}"
  fail "${#failures[@]} problem(s) after $cuts power cuts"
fi
echo "PASS: $cuts of $cuts cuts left every stored epoch whole"
