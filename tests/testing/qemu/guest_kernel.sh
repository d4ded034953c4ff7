# SPDX-License-Identifier: Apache-2.0
# Shared by the qemu guest tests (capture_vivid_qemu, rigcald_power_cut_qemu);
# sourced, not run. The caller defines skip (exit 77) and fail (exit 1).

# require_qemu_guest_tools TOOL...: skips the test unless qemu-system-x86_64
# with TCG, a static busybox and each TOOL are here; sets $busybox.
require_qemu_guest_tools() {
  command -v qemu-system-x86_64 >/dev/null ||
    skip "qemu-system-x86_64 is not installed (scripts/install-deps.sh installs it)"
  qemu-system-x86_64 -accel help 2>/dev/null | grep -x tcg >/dev/null || skip "this qemu has no TCG accelerator"
  busybox=$(command -v busybox || true)
  [ -n "$busybox" ] && { ldd "$busybox" 2>&1 || true; } | grep "not a dynamic" >/dev/null ||
    skip "busybox-static is not installed"
  local tool
  for tool in cpio gzip dpkg-deb "$@"; do
    command -v "$tool" >/dev/null || skip "$tool is not installed (scripts/install-deps.sh installs it)"
  done
}

# fetch_guest_kernel CACHE PATTERN...: Debian's current linux-image-amd64,
# fetched once with `apt-get download` and unpacked into CACHE/kernel: the
# kernel (./boot/vmlinuz-*) and the members matching each tar PATTERN (the
# modules a test loads). Each test keeps its own CACHE, so that tests running
# side by side never unpack into the same folder.
fetch_guest_kernel() {
  local cache=$1
  shift
  ls "$cache"/kernel/boot/vmlinuz-* >/dev/null 2>&1 && return 0
  local pkg deb
  pkg=$(apt-cache depends linux-image-amd64 2>/dev/null | awk '/Depends: linux-image-[0-9]/ && !n++ {print $2}')
  if [ -z "$pkg" ] && [ "$(id -u)" = 0 ]; then
    apt-get update -qq && pkg=$(apt-cache depends linux-image-amd64 | awk '/Depends: linux-image-[0-9]/ && !n++ {print $2}')
  fi
  [ -n "$pkg" ] || skip "cannot tell which kernel package linux-image-amd64 names (apt-get update?)"
  (cd "$cache" && rm -f linux-image-*.deb && apt-get download -q "$pkg" 2>&1 | grep -v "unsandboxed" || true)
  deb=$(ls "$cache"/linux-image-*.deb 2>/dev/null | head -1)
  [ -n "$deb" ] || skip "apt-get download $pkg failed"
  rm -rf "$cache/kernel.tmp" && mkdir -p "$cache/kernel.tmp"
  dpkg-deb --fsys-tarfile "$deb" | tar -x -C "$cache/kernel.tmp" --wildcards './boot/vmlinuz-*' "$@"
  rm -rf "$cache/kernel" && mv "$cache/kernel.tmp" "$cache/kernel" && rm -f "$deb"
}

# copy_kernel_modules FROM TO NAME...: each module NAME found under FROM
# (Debian ships them xz- or zstd-compressed), uncompressed as TO/NAME.ko, for
# busybox's insmod.
copy_kernel_modules() {
  local from=$1 to=$2 m found
  shift 2
  for m in "$@"; do
    found=$(find "$from" -name "$m.ko*" | head -1)
    [ -n "$found" ] || fail "module $m missing from the kernel package"
    case "$found" in
      *.xz) xz -dc "$found" > "$to/$m.ko" ;;
      *.zst) zstd -qdc "$found" > "$to/$m.ko" ;;
      *) cp "$found" "$to/$m.ko" ;;
    esac
  done
}
