#!/usr/bin/env bash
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

command -v qemu-system-x86_64 >/dev/null || skip "qemu-system-x86_64 is not installed (scripts/install-deps.sh installs it)"
qemu-system-x86_64 -accel help 2>/dev/null | grep -qx tcg || skip "this qemu has no TCG accelerator"
busybox=$(command -v busybox || true)
[ -n "$busybox" ] && { ldd "$busybox" 2>&1 || true; } | grep -q "not a dynamic" ||
  skip "busybox-static is not installed"
for tool in cpio gzip dpkg-deb; do command -v $tool >/dev/null || skip "$tool is not installed"; done

mkdir -p "$cache"
cache=$(realpath "$cache")
# --- kernel: Debian's current linux-image-amd64, cached ----------------------
if ! ls "$cache"/kernel/boot/vmlinuz-* >/dev/null 2>&1; then
  pkg=$(apt-cache depends linux-image-amd64 2>/dev/null | awk '/Depends: linux-image-[0-9]/{print $2; exit}')
  if [ -z "$pkg" ] && [ "$(id -u)" = 0 ]; then
    apt-get update -qq && pkg=$(apt-cache depends linux-image-amd64 | awk '/Depends: linux-image-[0-9]/{print $2; exit}')
  fi
  [ -n "$pkg" ] || fail "cannot tell which kernel package linux-image-amd64 names (apt-get update?)"
  (cd "$cache" && rm -f linux-image-*.deb && apt-get download -q "$pkg" 2>&1 | grep -v "unsandboxed" || true)
  deb=$(ls "$cache"/linux-image-*.deb 2>/dev/null | head -1)
  [ -n "$deb" ] || fail "apt-get download $pkg failed"
  rm -rf "$cache/kernel.tmp" && mkdir -p "$cache/kernel.tmp"
  dpkg-deb --fsys-tarfile "$deb" |
    tar -x -C "$cache/kernel.tmp" --wildcards './boot/vmlinuz-*' './lib/modules/*/kernel/drivers/media/*'
  rm -rf "$cache/kernel" && mv "$cache/kernel.tmp" "$cache/kernel" && rm -f "$deb"
fi
vmlinuz=$(ls "$cache"/kernel/boot/vmlinuz-* | head -1)
media=$(ls -d "$cache"/kernel/lib/modules/*/kernel/drivers/media)

# --- libcamera: the vimc module (built once, cached) and the vimc IPA --------
libcamera_checks=5
libcamera_skip=
libcamera_so=$(ldd "$rigcal" | awk '/libcamera\.so/{print $3; exit}')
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
for m in mc videodev rc-core cec videobuf2-common videobuf2-v4l2 videobuf2-memops \
         videobuf2-vmalloc videobuf2-dma-contig v4l2-dv-timings v4l2-tpg vivid; do
  found=$(find "$media" -name "$m.ko*" | head -1)
  [ -n "$found" ] || fail "module $m missing from the kernel package"
  case "$found" in
    *.xz) xz -dc "$found" > "$root/modules/$m.ko" ;;
    *.zst) zstd -qdc "$found" > "$root/modules/$m.ko" ;;
    *) cp "$found" "$root/modules/$m.ko" ;;
  esac
done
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
  timeout 240 qemu-system-x86_64 -accel tcg -cpu max -smp 2 -m 2048 -nographic -no-reboot \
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
[ $status -ne 124 ] || fail "the guest did not finish within 240 s"
grep -aq "RIGCAL-VIVID DONE" "$log" || { tail -40 "$log"; fail "the guest did not finish its checks"; }
passes=$(grep -ac "RIGCAL-VIVID PASS" "$log")
if grep -aq "RIGCAL-VIVID FAIL" "$log"; then
  grep -a -B2 -A40 -- "----- /tmp/fault.txt" "$log" | head -60
  fail "$(grep -ac 'RIGCAL-VIVID FAIL' "$log") check(s) failed in the guest"
fi
expected=$(( 16 + libcamera_checks ))
[ "$passes" -eq "$expected" ] || fail "expected $expected passing checks, saw $passes"
echo "PASS: $passes checks"
