#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The Debian packages: cpack -G DEB builds rigcal and rigcal-dbgsym from this
# build tree; rigcal's control file names its runtime dependencies; unpacked
# into a scratch root (dpkg-deb -x) it holds every installed file, its
# programs are stripped and link to debug files that rigcal-dbgsym holds by
# build id, its copyright file is machine-readable (DEP-5) and names
# Apache-2.0, its rigcal runs (--version, export --help) and systemd-analyze
# verify accepts its unit. `cmake --install` installs the same split.
set -euo pipefail
build=$(realpath "$1")
for tool in cpack dpkg-deb dpkg-shlibdeps readelf gdb; do
  command -v "$tool" >/dev/null || { echo "SKIP: $tool is not installed (apt-get install cmake dpkg-dev binutils gdb)"; exit 77; }
done
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT

cpack -G DEB --config "$build/CPackConfig.cmake" -B "$work/out" >"$work/cpack.log" 2>&1 || {
  tail -20 "$work/cpack.log"; echo "cpack failed"; exit 1; }
deb=$(ls "$work"/out/rigcal_*.deb 2>/dev/null | head -1)
dbgsym=$(ls "$work"/out/rigcal-dbgsym_*.deb 2>/dev/null | head -1)
[ -f "$deb" ] || { echo "cpack made no rigcal_*.deb:"; ls "$work/out"; exit 1; }
[ -f "$dbgsym" ] || { echo "cpack made no rigcal-dbgsym_*.deb:"; ls "$work/out"; exit 1; }
echo "packages: $(basename "$deb") ($(du -k "$deb" | cut -f1) KiB), $(basename "$dbgsym") ($(du -k "$dbgsym" | cut -f1) KiB)"
[ "$(dpkg-deb -f "$dbgsym" Depends)" = "rigcal (= $(dpkg-deb -f "$deb" Version))" ] || {
  echo "rigcal-dbgsym does not depend on this rigcal: $(dpkg-deb -f "$dbgsym" Depends)"; exit 1; }

depends=$(dpkg-deb -f "$deb" Depends)
echo "Depends: $depends"
for lib in libopencv-core libturbojpeg libspdlog libc6 systemd python3-numpy; do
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
# Stripped programs (no .debug_* section, a .gnu_debuglink) whose debug
# information sits under lib/debug/.build-id/ of the second root, found by the
# program's build id as gdb finds it.
check_split() {  # program debug-root
  # readelf's output is read whole (grep -q on a pipe would close it early:
  # SIGPIPE under pipefail).
  local program=$1 debug_root=$2 sections id debug
  sections=$(readelf -S -W "$program")
  if grep -q '\.debug_' <<<"$sections"; then
    echo "$program is not stripped:"; grep '\.debug_' <<<"$sections"; exit 1
  fi
  grep -q '\.gnu_debuglink' <<<"$sections" || { echo "$program has no .gnu_debuglink"; exit 1; }
  id=$(readelf -n "$program" | sed -n 's/.*Build ID: \([0-9a-f]*\).*/\1/p')
  [ -n "$id" ] || { echo "$program has no build id"; exit 1; }
  debug="$debug_root/.build-id/${id:0:2}/${id:2}.debug"
  [ -f "$debug" ] || { echo "no debug file $debug for $program"; ls -R "$debug_root" | head; exit 1; }
  grep -q '\.debug_line' <<<"$(readelf -S -W "$debug" 2>/dev/null)" || {
    echo "$debug holds no debug information"; exit 1; }
  echo "$(basename "$program"): stripped, $(du -k "$program" | cut -f1) KiB; debug information $(du -k "$debug" | cut -f1) KiB by build id ${id:0:12}..."
}
dbgroot="$work/dbgsym"
dpkg-deb -x "$dbgsym" "$dbgroot"
for program in rigcal rigcald; do check_split "$root/usr/bin/$program" "$dbgroot/usr/lib/debug"; done
stray=$(cd "$root" && find . -path ./usr/lib/debug -prune -o -name '*.debug' -print)
[ -z "$stray" ] || { echo "the rigcal package holds debug files: $stray"; exit 1; }
# The Python module rigcal, split like the programs, and importable from the
# package's Python path by Debian's python3.
pydir=$(cd "$root/usr/lib" && ls -d python3*/dist-packages 2>/dev/null | head -1)
module=$(ls "$root/usr/lib/$pydir"/rigcal/_rigcal*.so 2>/dev/null | head -1)
[ -n "$module" ] && [ -f "$root/usr/lib/$pydir/rigcal/__init__.py" ] || {
  echo "the package lacks the Python module rigcal under /usr/lib/python3*/dist-packages"; exit 1; }
check_split "$module" "$dbgroot/usr/lib/debug"
imported=$(PYTHONPATH="$root/usr/lib/$pydir" /usr/bin/python3 -c 'import rigcal; print(rigcal.lens_models)' 2>&1) || {
  echo "python3 -c 'import rigcal' failed on the package's module: $imported"; exit 1; }
echo "python3: import rigcal from /usr/lib/$pydir: $imported"
cmake --install "$build" --prefix "$work/installed" >"$work/install.log" 2>&1 || {
  tail -20 "$work/install.log"; echo "cmake --install failed"; exit 1; }
for program in rigcal rigcald; do check_split "$work/installed/bin/$program" "$work/installed/lib/debug"; done
check_split "$(ls "$work/installed/lib/$pydir"/rigcal/_rigcal*.so)" "$work/installed/lib/debug"
echo "cmake --install: the same split"
# gdb, pointed at the unpacked rigcal-dbgsym, finds the source lines of the
# stripped program (and none without it).
gdb_line() { gdb -batch -nx "$@" -ex 'info line main' "$root/usr/bin/rigcal" 2>&1; }
found=$(gdb_line -iex "set debug-file-directory $dbgroot/usr/lib/debug")
grep -q 'Line [0-9]* of ".*tools/rigcal/main.cpp"' <<<"$found" || {
  echo "gdb found no source line of main with rigcal-dbgsym:"; echo "$found"; exit 1; }
! grep -q 'Line [0-9]* of ' <<<"$(gdb_line -iex "set debug-file-directory $work/none")" || {
  echo "gdb found source lines in the stripped program alone"; exit 1; }
echo "gdb: $(grep -o 'Line [0-9]* of "[^"]*"' <<<"$found" | head -1) with rigcal-dbgsym, none without"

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
