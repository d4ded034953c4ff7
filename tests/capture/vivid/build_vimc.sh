#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Builds the vimc test driver (the media-controller camera libcamera's vimc
# pipeline handler drives) as an out-of-tree module for the cached Debian
# kernel: Debian 12 builds vivid but not vimc (# CONFIG_VIDEO_VIMC is not set).
# The source is the vimc folder of linux-source-X.Y at the kernel package's
# own version, built against that version's linux-headers and linux-kbuild
# (all fetched with `apt-get download`, unpacked in a scratch folder).
#
# usage: build_vimc.sh KERNEL_DIR OUT_KO
#   KERNEL_DIR: the unpacked kernel package (holds lib/modules/RELEASE/)
# Exit 0 built, 77 cannot be built here (the reason on stdout), 1 failed.
set -euo pipefail
kernel_dir=$1
out=$2
skip() { echo "$*"; exit 77; }

release=$(basename "$(ls -d "$kernel_dir"/lib/modules/*/ | head -1)")
abi=${release%-*}                  # 6.1.0-58
series=$(echo "$release" | cut -d. -f1,2)   # 6.1
for tool in make gcc strip xz dpkg-deb apt-cache apt-get; do
  command -v "$tool" >/dev/null || skip "$tool is not installed"
done
version=$(apt-cache show --no-all-versions "linux-image-$release" 2>/dev/null |
  awk '/^Version:/ && !n++ {print $2}')
[ -n "$version" ] || skip "apt knows no linux-image-$release (apt-get update?)"

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
packages=("linux-source-$series=$version" "linux-headers-$release=$version"
          "linux-headers-$abi-common=$version" "linux-kbuild-$series=$version")
(cd "$work" && apt-get download -q "${packages[@]}" > download.log 2>&1) ||
  skip "apt-get download ${packages[*]} failed: $(grep -v unsandboxed "$work/download.log" | tail -1)"
root=$work/root
for deb in "$work"/linux-headers-*.deb "$work"/linux-kbuild-*.deb; do dpkg-deb -x "$deb" "$root"; done
dpkg-deb --fsys-tarfile "$work"/linux-source-*.deb |
  tar -x -O "./usr/src/linux-source-$series.tar.xz" | xz -dc |
  tar -x -C "$work" --wildcards "linux-source-$series/drivers/media/test-drivers/vimc/*"
headers=$root/usr/src/linux-headers-$release
# Debian's per-flavour Makefile includes the common tree by absolute path.
sed -i "s|^include /usr/src/|include $root/usr/src/|" "$headers/Makefile"
src=$work/linux-source-$series/drivers/media/test-drivers/vimc
make -C "$headers" M="$src" CONFIG_VIDEO_VIMC=m -j2 modules > "$work/build.log" 2>&1 || {
  tail -20 "$work/build.log"
  exit 1
}
mkdir -p "$(dirname "$out")"
# Without its debug info the module is a tenth the size in the initramfs.
strip --strip-debug -o "$out.tmp" "$src/vimc.ko" && mv "$out.tmp" "$out"
echo "built vimc for $release from linux-source-$series $version"
