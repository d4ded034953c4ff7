#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# kill -9 of rigcald during epoch writes, RUNS times over (default 20): only whole epochs are
# ever visible, every restart opens a new session, nothing is overwritten.
# rigcald runs on the virtual rig with an interval trigger of 50 ms, so it is
# always in the middle of writing one. Few poses: the rig stays at its last
# one and epochs go on, and each start (20 of them, slow under the
# sanitizers) generates less of a scene.
#
# usage: kill_test.sh RIGCALD [RUNS]
set -euo pipefail
rigcald="$1"
runs="${2:-20}"
work=$(mktemp -d); trap 'kill -9 $(jobs -p) 2>/dev/null || true; rm -rf "$work"' EXIT
cat > "$work/rigcald.conf" <<CONF
[daemon]
field = $work/field.csv
output = $work/sessions
calibration = $work/calibration
socket = $work/control.sock
trigger = interval
interval_s = 0.05
[virtual]
cameras = 3
width = 640
height = 360
poses = 4
CONF

check() {
  python3 - "$work/sessions" <<'PY'
import json, os, sys
root = sys.argv[1]
epochs = 0
for session in sorted(os.listdir(root)):
    sdir = os.path.join(root, session)
    if session.startswith('.'):
        continue
    for epoch in sorted(os.listdir(sdir)):
        if epoch.startswith('.'):
            continue  # a temporary the kill interrupted: invisible to readers
        edir = os.path.join(sdir, epoch)
        with open(os.path.join(edir, 'epoch.json')) as f:
            meta = json.load(f)  # a half-written epoch.json fails here
        assert meta['id'] == epoch, (edir, meta['id'])
        assert meta['cameras'], edir
        for cam in meta['cameras']:
            data = open(os.path.join(edir, cam['image']), 'rb').read()
            assert data[:2] == b'\xff\xd8' and data.rstrip(b'\0')[-2:] == b'\xff\xd9', (edir, cam['image'])
        epochs += 1
print(epochs)
PY
}

sessions_before=0
for run in $(seq 1 "$runs"); do
  "$rigcald" --config "$work/rigcald.conf" --log-level warn &
  pid=$!
  # Wait for this run's first epoch, then kill it at a random moment.
  for _ in $(seq 1 300); do
    n=$( (find "$work/sessions" -mindepth 2 -maxdepth 2 -name 'e*' -type d 2>/dev/null || true) | wc -l)
    [ "$n" -gt "$sessions_before" ] && break
    kill -0 $pid 2>/dev/null || { echo "rigcald exited early (run $run)"; exit 1; }
    sleep 0.05
  done
  sleep "0.$(( RANDOM % 4 ))$(( RANDOM % 10 ))"
  kill -9 $pid
  wait $pid 2>/dev/null || true
  sessions_before=$(find "$work/sessions" -mindepth 2 -maxdepth 2 -name 'e*' -type d | wc -l)
  whole=$(check) || { echo "run $run: a visible epoch is not whole"; exit 1; }
done
sessions=$(find "$work/sessions" -mindepth 1 -maxdepth 1 -type d ! -name '.*' | wc -l)
echo "$runs kills: $whole whole epochs in $sessions sessions, none partial"
[ "$sessions" -eq "$runs" ] || { echo "expected $runs sessions, one per run"; exit 1; }
