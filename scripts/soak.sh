#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Soak run: rigcald on the virtual 8-camera rig at 1080p for MINUTES, an
# interval trigger every few seconds and an on-board calibration every
# CALIBRATE_AFTER epochs (a few minutes). Prints
#   soak: N epochs stored, 0 lost, 0 partial, RSS X -> Y MB, fds A -> B, drops D
# and exits non-zero when an epoch was lost (captured but never stored) or
# partial (an epoch directory without all of its images and epoch.json, or a
# temporary left behind), or when RSS or open descriptors grew by more than
# 10 % from the end of the warm-up (the first calibration, or a third of the
# run) to the end.
#
# usage: scripts/soak.sh MINUTES      (builds rigcald with the release preset)
# environment: SOAK_INTERVAL_S (6), SOAK_CALIBRATE_AFTER (30), SOAK_DIR (a
# fresh temporary directory, removed when the run passes), SOAK_BUILD_DIR (build/ci if built, else
# build/release).
set -euo pipefail
cd "$(dirname "$0")/.."

minutes=${1:?usage: scripts/soak.sh MINUTES}
interval=${SOAK_INTERVAL_S:-6}
calibrate_after=${SOAK_CALIBRATE_AFTER:-30}
# The ci preset's build (optimised, as release) when there is one.
build=${SOAK_BUILD_DIR:-$([ -x build/ci/tools/rigcald/rigcald ] && echo build/ci || echo build/release)}
dir=${SOAK_DIR:-$(mktemp -d /tmp/rigcal-soak.XXXXXX)}
mkdir -p "$dir"
# A temporary directory of its own goes when the run passes; a failed run
# keeps it (rigcald.log, the sessions) and names it.
own_dir=$([ -z "${SOAK_DIR:-}" ] && echo 1 || true)

if [ ! -x "$build/tools/rigcald/rigcald" ] && [ "$build" = build/release ]; then
  cmake --preset release >/dev/null
  cmake --build --preset release -j "$(nproc)" --target rigcald >/dev/null
fi

cat >"$dir/rigcald.conf" <<CONF
[daemon]
field = $dir/field.csv
output = $dir/sessions
calibration = $dir/calibration
socket = $dir/control.sock
trigger = interval
interval_s = $interval
calibrate_after = $calibrate_after
max_pending_epochs = 2

[virtual]
cameras = 8
width = 1920
height = 1080
poses = 24
seed = 1
CONF

"$build/tools/rigcald/rigcald" --config "$dir/rigcald.conf" --log-level warn \
  >"$dir/rigcald.log" 2>&1 &
pid=$!
trap 'kill $pid 2>/dev/null || true' EXIT

status=0
python3 - "$pid" "$dir" "$minutes" <<'PY' || status=$?
import glob, json, os, socket, sys, time

pid, root, minutes = int(sys.argv[1]), sys.argv[2], float(sys.argv[3])
sock_path = os.path.join(root, "control.sock")

def ask(command, timeout=30.0):
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    s.settimeout(timeout)
    s.connect(sock_path)
    s.sendall((command + "\n").encode())
    data = b""
    while not data.endswith(b"\n"):
        chunk = s.recv(65536)
        if not chunk:
            break
        data += chunk
    s.close()
    return json.loads(data)

def alive():
    try:
        os.kill(pid, 0)
        return True
    except OSError:
        return False

def rss_mb():
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return 0.0

def fds():
    # The fewest over a second: the control socket's connection for the
    # status just asked may still be open on the daemon's side (+1 for a
    # moment); a leaked descriptor stays.
    counts = []
    for _ in range(5):
        counts.append(len(os.listdir(f"/proc/{pid}/fd")))
        time.sleep(0.2)
    return min(counts)

def fail(why):
    print(f"soak: {why}", file=sys.stderr)
    sys.exit(1)

# The virtual rig renders its poses first; the socket appears when it runs.
deadline = time.time() + 600
while not os.path.exists(sock_path):
    if not alive():
        fail("rigcald exited during start-up; see " + os.path.join(root, "rigcald.log"))
    if time.time() > deadline:
        fail("rigcald did not start within 10 minutes")
    time.sleep(1)

start = time.time()
end = start + 60 * minutes
warm = None            # (rss, fds) once warmed up
calibrations = 0
failed_calibrations = 0
samples = []           # (rss, fds) while no calibration runs, after warm-up
status = None
peak_calibration_mb = 0.0  # the calibration process's own, not counted in rigcald's RSS
while time.time() < end:
    if not alive():
        fail("rigcald died; see " + os.path.join(root, "rigcald.log"))
    try:
        status = ask("status")
    except (OSError, ValueError) as e:
        fail(f"status failed: {e}")
    cal = status.get("calibration", {}).get("state")
    peak_calibration_mb = max(peak_calibration_mb,
                              status.get("calibration", {}).get("peak_memory_mb", 0.0))
    # The daemon counts them: one that ends and the next that starts between
    # two samples would not show as a change of state.
    calibrations = status.get("calibration", {}).get("done", 0)
    failed_calibrations = status.get("calibration", {}).get("failed", 0)
    idle = cal != "running"
    warmed = calibrations >= 1 or time.time() - start > (end - start) / 3
    if warmed and idle:
        sample = (rss_mb(), fds())
        if warm is None:
            warm = sample
        samples.append(sample)
    time.sleep(5)

# Drain: no more triggers count; wait for what is in flight to be stored
# and for a running calibration to end (its working memory and open files
# are not a leak).
final = ask("status")
deadline = time.time() + 900
while final.get("epochs_in_flight", 0) > 0 or final.get("calibration", {}).get("state") == "running":
    if time.time() > deadline:
        break
    time.sleep(2)
    final = ask("status")
# Like is compared with like: the end is measured while no calibration
# runs; when one still runs after the drain, the last sample taken between
# calibrations stands for the end.
if final.get("calibration", {}).get("state") != "running":
    samples.append((rss_mb(), fds()))
if warm is None:
    warm = samples[0] if samples else (rss_mb(), fds())
last = samples[-1] if samples else (rss_mb(), fds())
captured = final.get("epochs_captured", 0)
stored = final.get("epochs", 0)
drops = sum(c.get("drops", 0) for c in final.get("cameras", []))

# Every stored epoch is whole: 8 images and an epoch.json that lists them.
epoch_dirs = [d for d in glob.glob(os.path.join(root, "sessions", "*", "*")) if os.path.isdir(d)]
partial = 0
for d in epoch_dirs:
    name = os.path.basename(d)
    if name.startswith("."):
        partial += 1  # a temporary left behind
        continue
    images = sorted(glob.glob(os.path.join(d, "cam*.jpg")))
    try:
        with open(os.path.join(d, "epoch.json")) as f:
            listed = json.load(f).get("cameras", [])
    except (OSError, ValueError):
        listed = None
    if len(images) != 8 or listed is None or len(listed) != 8:
        partial += 1
on_disk = len(epoch_dirs) - partial
lost = max(0, captured - stored) + max(0, stored - on_disk)
ok = lost == 0 and partial == 0
rss_growth = last[0] / warm[0] - 1 if warm[0] > 0 else 0
fd_growth = last[1] / warm[1] - 1 if warm[1] > 0 else 0
print(f"soak: {stored} epochs stored, {lost} lost, {partial} partial, "
      f"RSS {warm[0]:.0f} -> {last[0]:.0f} MB, fds {warm[1]} -> {last[1]}, drops {drops}")
print(f"soak: {minutes:g} min, {calibrations} calibrations ({failed_calibrations} failed), "
      f"{captured} captured, "
      f"{final.get('epochs_skipped_busy', 0)} triggers skipped while busy, "
      f"calibration {final.get('calibration', {}).get('state')}, "
      f"calibration process peak {peak_calibration_mb:.0f} MB", file=sys.stderr)
if rss_growth > 0.10:
    print(f"soak: RSS grew {100 * rss_growth:.0f} % after warm-up", file=sys.stderr)
    ok = False
if fd_growth > 0.10:
    print(f"soak: descriptors grew {100 * fd_growth:.0f} % after warm-up", file=sys.stderr)
    ok = False
sys.exit(0 if ok else 1)
PY
kill -TERM $pid 2>/dev/null || true
wait $pid 2>/dev/null || true
trap - EXIT
if [ "$status" = 0 ] && [ -n "$own_dir" ]; then
  rm -rf "$dir"
elif [ "$status" != 0 ]; then
  echo "soak: rigcald's log and the sessions are in $dir" >&2
fi
exit $status
