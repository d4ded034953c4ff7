#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# SIGTERM at any moment of rigcald's life is a clean stop: exit 0 and a last
# log line (issue 29, 9: in the first half second, while the virtual rig
# rendered its first pose, the default action killed it, exit 143, no line).
# Each run waits for rigcald's first line ("starting", logged once its
# handlers are in place: before main nothing can take a signal) and sends
# the signal after a different delay, from 0 to 1.5 s, so some land while it
# starts and some once it runs; on any machine, loaded or not, either is a
# stop that must be clean.
#
# usage: sigterm_test.sh RIGCALD
set -euo pipefail
rigcald="$1"
work=$(mktemp -d); trap 'kill -9 $(jobs -p) 2>/dev/null || true; rm -rf "$work"' EXIT
cat > "$work/rigcald.conf" <<CONF
[daemon]
field = $work/field.csv
output = $work/sessions
calibration = $work/calibration
socket = $work/control.sock
trigger = manual
[virtual]
cameras = 2
width = 640
height = 360
poses = 2
CONF
for delay in 0 0.05 0.2 0.5 1.5; do
  "$rigcald" --config "$work/rigcald.conf" --log-level info > "$work/out.log" 2>&1 &
  pid=$!
  for _ in $(seq 1 600); do
    grep -q "starting, config" "$work/out.log" && break
    sleep 0.05
  done
  sleep "$delay"
  kill -TERM "$pid"
  status=0
  wait "$pid" || status=$?
  if [ "$status" -ne 0 ]; then
    cat "$work/out.log"
    echo "FAIL: SIGTERM after $delay s: exit $status"
    exit 1
  fi
  if ! grep -qE "stopped after [0-9]+ epochs" "$work/out.log"; then
    cat "$work/out.log"
    echo "FAIL: SIGTERM after $delay s: no 'stopped after' line"
    exit 1
  fi
  echo "SIGTERM after $delay s: exit 0, $(grep -c 'asked to stop while starting' "$work/out.log" || true) while starting"
done
echo "PASS"
