#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# systemd-analyze verify on rigcald.service (ExecStart = the built rigcald),
# the sysusers and tmpfiles entries parsed, and the service's exposure
# (systemd-analyze security --offline) held at or below 2.5.
set -euo pipefail
unit=$(realpath "$1"); sysusers=$(realpath "$2"); tmpfiles=$(realpath "$3")
if ! command -v systemd-analyze >/dev/null; then
  echo "SKIP: systemd-analyze is not installed (apt-get install systemd)"; exit 77
fi
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
cp "$unit" "$work/rigcald.service"
cd "$work"
out=$(systemd-analyze verify ./rigcald.service 2>&1) || { echo "$out"; exit 1; }
if [ -n "$out" ]; then echo "systemd-analyze verify complained:"; echo "$out"; exit 1; fi
echo "verify: clean"

security=$(systemd-analyze security --offline=yes --threshold=25 ./rigcald.service 2>&1) || {
  echo "$security" | tail -3; echo "exposure above 2.5"; exit 1; }
echo "$security" | grep -E "Overall exposure" | sed "s/ [^ ]*$//"; echo

if command -v systemd-sysusers >/dev/null; then
  mkdir -p root/etc
  systemd-sysusers --root="$work/root" "$sysusers"
  grep -q '^rigcal:' root/etc/passwd || { echo "sysusers made no rigcal user"; exit 1; }
  grep -q '^video:.*rigcal' root/etc/group || { echo "sysusers did not put rigcal in video"; exit 1; }
  echo "sysusers: rigcal user in group video"
fi
if command -v systemd-tmpfiles >/dev/null; then
  systemd-tmpfiles --root="$work/root" --create "$tmpfiles" 2>/dev/null || true
  [ -d root/var/lib/rigcal/sessions ] || { echo "tmpfiles made no /var/lib/rigcal/sessions"; exit 1; }
  echo "tmpfiles: state directories created"
fi
