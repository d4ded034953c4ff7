#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Real-kernel capture test: boots Debian's kernel in qemu (TCG) with a busybox
# initramfs, loads vivid with eight webcam instances and runs `rigcal cameras`
# and `rigcal grab` against them, faults included (guest_init.sh). Then, when
# rigcal has the libcamera backend, libcamera's vimc IPA is installed and vimc
# can be built for the kernel (build_vimc.sh), it loads vimc and runs
# `rigcal cameras/grab --backend libcamera` against libcamera's vimc camera;
# otherwise those checks are skipped with the reason.
#
# usage: vivid_test.sh RIGCAL_BINARY CACHE_DIR
# The kernel package is fetched once with `apt-get download` into CACHE_DIR.
# Exit 0 pass, 1 fail, 77 skipped (qemu cannot run here).
set -euo pipefail
rigcal=$(realpath "$1")
cache=$2
here=$(cd "$(dirname "$0")" && pwd)
skip() { echo "SKIP: $*"; exit 77; }
fail() { echo "FAIL: $*"; exit 1; }

source "$here/../../testing/qemu/guest_kernel.sh"
require_qemu_guest_tools

mkdir -p "$cache"
cache=$(realpath "$cache")
fetch_guest_kernel "$cache" './lib/modules/*/kernel/drivers/media/*'
vmlinuz=$(ls "$cache"/kernel/boot/vmlinuz-* | head -1)
media=$(ls -d "$cache"/kernel/lib/modules/*/kernel/drivers/media)

# --- libcamera: the vimc module (built once, cached) and the vimc IPA --------
libcamera_checks=5
libcamera_skip=
libcamera_so=$(ldd "$rigcal" | awk '/libcamera\.so/ && !n++ {print $3}')
# libcamera looks in the /usr path it was built with; ldd may say /lib.
ipa_dir=$(dirname "$(realpath -m "${libcamera_so:-/nonexistent}")")/libcamera
vimc_ko=$cache/kernel/extra/vimc.ko
if [ -z "$libcamera_so" ]; then
  libcamera_skip="rigcal was built without libcamera (libcamera-dev)"
elif [ ! -e "$ipa_dir/ipa_vimc.so" ] || [ ! -e /usr/share/libcamera/ipa/vimc/vimc.conf ]; then
  libcamera_skip="libcamera's vimc IPA module is not installed (libcamera-ipa; scripts/install-deps.sh installs it)"
elif [ ! -e "$vimc_ko" ] && ! why=$("$here/build_vimc.sh" "$cache/kernel" "$vimc_ko" 2>&1); then
  libcamera_skip="vimc cannot be built for this kernel: $(echo "$why" | tail -3 | tr '\n' ' ')"
fi
if [ -n "$libcamera_skip" ]; then
  echo "SKIP libcamera checks: $libcamera_skip"
  libcamera_checks=0
fi

# --- initramfs: busybox, the media modules, rigcal and its libraries --------
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
root=$work/root
mkdir -p "$root"/{bin,modules,rigcal,proc,sys,dev,tmp}
cp "$busybox" "$root/bin/busybox"
for applet in sh mount insmod sleep poweroff grep cat cut echo mkdir ls wc; do
  ln -s busybox "$root/bin/$applet"
done
copy_kernel_modules "$media" "$root/modules" mc videodev rc-core cec videobuf2-common \
  videobuf2-v4l2 videobuf2-memops videobuf2-vmalloc videobuf2-dma-contig v4l2-dv-timings v4l2-tpg vivid
if command -v strip >/dev/null; then strip -o "$root/rigcal/rigcal" "$rigcal"; else cp "$rigcal" "$root/rigcal/rigcal"; fi
binaries=("$rigcal")
if [ "$libcamera_checks" -gt 0 ]; then
  cp "$vimc_ko" "$root/modules/vimc.ko"
  # Where libcamera looks for them: the IPA module with its signature, the
  # proxy that runs it isolated if the signature does not verify, its config.
  mkdir -p "$root$ipa_dir" "$root/usr/share/libcamera/ipa/vimc"
  for f in ipa_vimc.so ipa_vimc.so.sign vimc_ipa_proxy; do
    [ -e "$ipa_dir/$f" ] && cp "$ipa_dir/$f" "$root$ipa_dir/" && binaries+=("$ipa_dir/$f")
  done
  cp /usr/share/libcamera/ipa/vimc/vimc.conf "$root/usr/share/libcamera/ipa/vimc/"
fi
for binary in "${binaries[@]}"; do
  for lib in $(ldd "$binary" 2>/dev/null | grep -o '/[^ ]*'); do
    [ -e "$root$lib" ] && continue
    mkdir -p "$root$(dirname "$lib")"
    cp -L "$lib" "$root$lib"
  done
done
cp "$here/guest_init.sh" "$root/init"
chmod +x "$root/init"
(cd "$root" && find . | cpio -o -H newc --quiet | gzip -1) > "$work/initrd.gz"

# --- boot -------------------------------------------------------------------
# no_timer_check: on a loaded host TCG runs the kernel's early IO-APIC timer
# check too slowly and the kernel panics before /init. A guest that panics
# before the first check is booted once more; a failing check never is.
log=$cache/last-run.log
boot() {
  echo "booting $(basename "$vmlinuz") under TCG; guest console in $log"
  start=$(date +%s)
  set +e
  timeout 420 qemu-system-x86_64 -accel tcg -cpu max -smp 2 -m 2048 -nographic -no-reboot \
    -kernel "$vmlinuz" -initrd "$work/initrd.gz" \
    -append "console=ttyS0 panic=-1 quiet loglevel=3 no_timer_check" > "$log" 2>&1 < /dev/null
  status=$?
  set -e
  echo "guest ran $(( $(date +%s) - start )) s (qemu exit $status)"
}
boot
if ! grep -aq "RIGCAL-VIVID" "$log" && grep -aq "Kernel panic" "$log"; then
  grep -a -m1 "Kernel panic" "$log"
  echo "the guest kernel panicked before /init; booting once more"
  boot
fi
grep -a "RIGCAL-VIVID" "$log" || true
[ $status -ne 124 ] || fail "the guest did not finish within 420 s"
grep -aq "RIGCAL-VIVID DONE" "$log" || { tail -40 "$log"; fail "the guest did not finish its checks"; }
passes=$(grep -ac "RIGCAL-VIVID PASS" "$log")
if grep -aq "RIGCAL-VIVID FAIL" "$log"; then
  grep -a -B2 -A40 -- "----- /tmp/fault.txt" "$log" | head -60
  fail "$(grep -ac 'RIGCAL-VIVID FAIL' "$log") check(s) failed in the guest"
fi
expected=$(( 16 + libcamera_checks ))
[ "$passes" -eq "$expected" ] || fail "expected $expected passing checks, saw $passes"
echo "PASS: $passes checks"
