#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The Debian package: cpack -G DEB builds it from this build tree; its control
# file names its runtime dependencies; unpacked into a scratch root
# (dpkg-deb -x) it holds every installed file, its copyright file is
# machine-readable (DEP-5) and names Apache-2.0, its rigcal runs (--version,
# export --help) and systemd-analyze verify accepts its unit.
set -euo pipefail
build=$(realpath "$1")
for tool in cpack dpkg-deb dpkg-shlibdeps; do
  command -v "$tool" >/dev/null || { echo "SKIP: $tool is not installed (apt-get install cmake dpkg-dev)"; exit 77; }
done
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT

cpack -G DEB --config "$build/CPackConfig.cmake" -B "$work/out" >"$work/cpack.log" 2>&1 || {
  tail -20 "$work/cpack.log"; echo "cpack failed"; exit 1; }
debs=("$work"/out/*.deb)
[ -f "${debs[0]}" ] || { echo "cpack made no .deb"; exit 1; }
deb=${debs[0]}
echo "package: $(basename "$deb")"

depends=$(dpkg-deb -f "$deb" Depends)
echo "Depends: $depends"
for lib in libopencv-core libturbojpeg libspdlog libc6 systemd; do
  grep -q "$lib" <<<"$depends" || { echo "Depends does not name $lib"; exit 1; }
done

root="$work/root"
dpkg-deb -x "$deb" "$root"
for f in usr/bin/rigcal usr/bin/rigcald \
         usr/lib/systemd/system/rigcald.service \
         usr/lib/sysusers.d/rigcal.conf usr/lib/tmpfiles.d/rigcal.conf \
         usr/share/doc/rigcal/README.md usr/share/doc/rigcal/copyright \
         usr/share/doc/rigcal/docs/README.md usr/share/doc/rigcal/docs/formats.md \
         usr/share/doc/rigcal/docs/camera-model.md usr/share/doc/rigcal/docs/markers.md \
         usr/share/doc/rigcal/docs/web-api.md usr/share/doc/rigcal/rigcald.conf.example \
         usr/share/doc/rigcal/70-rigcal-cameras.rules.example; do
  [ -e "$root/$f" ] || { echo "the package lacks /$f"; exit 1; }
done
copyright="$root/usr/share/doc/rigcal/copyright"
head -1 "$copyright" | grep -qx 'Format: https://www.debian.org/doc/packaging-manuals/copyright-format/1.0/' || {
  echo "the copyright file is not DEP-5 (first line: $(head -1 "$copyright"))"; exit 1; }
for line in 'Upstream-Name: rigcal' 'Files: \*' 'License: Apache-2.0'; do
  grep -qx "$line" "$copyright" || { echo "the copyright file lacks '$line'"; exit 1; }
done
echo "copyright: DEP-5, Apache-2.0"
grep -q '^ExecStart=/usr/bin/rigcald ' "$root/usr/lib/systemd/system/rigcald.service" || {
  echo "the unit does not start /usr/bin/rigcald:"; grep ExecStart "$root/usr/lib/systemd/system/rigcald.service"; exit 1; }

version=$("$root/usr/bin/rigcal" --version)
echo "$version"
grep -q '^rigcal [0-9]' <<<"$version" || { echo "rigcal --version printed '$version'"; exit 1; }
"$root/usr/bin/rigcal" export --help >"$work/help.txt"
grep -q -- '--format' "$work/help.txt" || { echo "rigcal export --help lacks --format"; cat "$work/help.txt"; exit 1; }
echo "rigcal export --help: $(head -1 "$work/help.txt" | cut -c1-60)..."

if command -v systemd-analyze >/dev/null; then
  # The installed unit as it is, but for ExecStart naming the scratch root's
  # rigcald (verify checks that the binary exists; --root would want a whole
  # system's units in the scratch root).
  mkdir "$work/unit"
  sed "s#^ExecStart=/usr/bin/rigcald #ExecStart=$root/usr/bin/rigcald #" \
    "$root/usr/lib/systemd/system/rigcald.service" >"$work/unit/rigcald.service"
  out=$(cd "$work/unit" && systemd-analyze verify ./rigcald.service 2>&1) || { echo "$out"; exit 1; }
  if [ -n "$out" ]; then echo "systemd-analyze verify complained:"; echo "$out"; exit 1; fi
  echo "systemd-analyze verify: clean"
fi
