#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# /init of the power-cut guest (powercut_test.sh), run from its read-only
# root image once the initramfs has loaded ext4 and virtio-blk and switched to
# it (/proc, /sys and /dev are mounted). The disk /dev/vda holds
# rigcald's sessions and calibration; the host kills qemu at a moment of its
# choosing. Each boot:
#   1. mounts the disk (ext4 replays its journal), unmounts it, `e2fsck -fn`;
#   2. checks everything the previous boot left (powercut_epoch_check);
#   3. unless this is the last boot, starts rigcald (new session) on the
#      virtual rig with a fast interval trigger and on-board calibrations, and
#      lets it run until the power is cut.
# Lines for the host start with "PC-".
export PATH=/bin:/sbin
mkdir -p /tmp && mount -t tmpfs tmpfs /tmp

boot=0 last=0 skip_fsync=0 calibrate=0
for word in $(cat /proc/cmdline); do
  case "$word" in
    rigcal_boot=*) boot=${word#rigcal_boot=} ;;
    rigcal_last=1) last=1 ;;
    rigcal_calibrate=1) calibrate=1 ;;
    rigcal_skip_directory_fsync=1) skip_fsync=1 ;;
  esac
done
echo "PC-BOOT $boot at $(cut -d" " -f1 /proc/uptime) s"

mount -t ext4 /dev/vda /data || { echo "PC-FAIL mount"; poweroff -f; }
umount /data
e2fsck -fn /dev/vda > /tmp/fsck.txt 2>&1
echo "PC-FSCK $? at $(cut -d" " -f1 /proc/uptime) s"
cat /tmp/fsck.txt
mount -t ext4 /dev/vda /data || { echo "PC-FAIL mount"; poweroff -f; }
mkdir -p /data/sessions /data/calibration

/rigcal/powercut_epoch_check /data/sessions /data/calibration
echo "PC-CHECK-DONE at $(cut -d" " -f1 /proc/uptime) s"

if [ "$last" = 1 ]; then
  umount /data
  echo "PC-DONE"
  poweroff -f
fi

# With rigcal_calibrate=1: 8 poses of 2 cameras at 800x450 (seed 2): after
# the 8 poses each camera has seen enough of the field for a well-conditioned
# on-board calibration (no rank defect; 0.6 s on the host), short enough for
# TCG; the rig then stands still, and calibrations follow every 8 epochs.
# Without: 2 poses and no calibration. These boots' cuts come within 6 s of
# the first epoch, before a calibration could write, and a calibration's
# 30 s of TCG would only take CPU from the rest of the suite.
poses=2 calibrate_after=0
[ "$calibrate" = 1 ] && poses=8 calibrate_after=8
cat > /tmp/rigcald.conf <<CONF
[daemon]
field = /tmp/field.csv
output = /data/sessions
calibration = /data/calibration
socket = /tmp/control.sock
trigger = interval
interval_s = 0.25
calibrate_after = $calibrate_after
# Calibrations only where calibrate_after asks for them (see above), not
# also to judge the live verdict's precision.
judge_precision = false
max_pending_epochs = 2
workers = 1
[virtual]
cameras = 2
width = 800
height = 450
poses = $poses
seed = 2
CONF
ls /data/sessions > /tmp/sessions-before
echo "PC-START-RIGCALD at $(cut -d" " -f1 /proc/uptime) s"
if [ "$skip_fsync" = 1 ]; then
  # The test-only switch: fsync() of a directory does nothing.
  export LD_PRELOAD=/rigcal/skip_directory_fsync.so ASAN_OPTIONS=verify_asan_link_order=0
fi
/rigcal/rigcald --config /tmp/rigcald.conf --log-level debug 2>&1 &
# The session this boot writes: the one that was not there before.
while :; do
  for s in $(ls /data/sessions); do
    grep -qx "$s" /tmp/sessions-before || { echo "PC-SESSION $s at $(cut -d" " -f1 /proc/uptime) s"; break 2; }
  done
  sleep 0.2
done
# The stale temporaries are gone once the daemon has opened its session.
/rigcal/powercut_epoch_check /data/sessions /data/calibration --temporaries-only | sed 's/^PC-TEMP/PC-TEMP-AFTER-RESTART/'
echo "PC-RUNNING at $(cut -d" " -f1 /proc/uptime) s"
wait
echo "PC-FAIL rigcald ended before the power was cut"
poweroff -f
