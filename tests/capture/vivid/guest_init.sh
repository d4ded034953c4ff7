#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# /init of the qemu guest: loads vivid with eight webcam instances and runs
# rigcal's capture commands against them. Every check prints one line
# "RIGCAL-VIVID PASS|FAIL <name>"; the host script counts them.
export PATH=/bin
mount -t proc proc /proc
mount -t sysfs sysfs /sys
mount -t devtmpfs devtmpfs /dev
mkdir -p /tmp && mount -t tmpfs tmpfs /tmp
R=/rigcal/rigcal

check() {  # check NAME COMMAND...: PASS when the command succeeds
  name=$1; shift
  if "$@"; then echo "RIGCAL-VIVID PASS $name"; else echo "RIGCAL-VIVID FAIL $name"; fi
}
show() { echo "----- $1"; cat "$1"; echo "-----"; }

for m in mc videodev rc-core cec videobuf2-common videobuf2-v4l2 videobuf2-memops \
         videobuf2-vmalloc videobuf2-dma-contig v4l2-dv-timings v4l2-tpg; do
  insmod /modules/$m.ko || echo "RIGCAL-VIVID FAIL insmod-$m"
done
check load-vivid insmod /modules/vivid.ko n_devs=8 node_types=0x1 input_types=0x0

# Enumerate: eight capture cameras with stable (sysfs) ids.
$R cameras --formats > /tmp/cameras.txt 2>&1
show /tmp/cameras.txt
check enumerate-8 [ "$(grep -c '^platform:vivid-00[0-7]-video-index0 ' /tmp/cameras.txt)" = 8 ]
check formats-listed grep -q 'YUYV 320x180: .*30' /tmp/cameras.txt
ids=$(grep '^platform:vivid' /tmp/cameras.txt | cut -d' ' -f1)
set -- $ids
A=$1 B=$2 C=$3 D=$4

# Controls: read them, set one on every camera and read it back.
$R cameras --camera "$A" --controls > /tmp/controls.txt 2>&1
show /tmp/controls.txt
check controls-listed grep -q 'Brightness = ' /tmp/controls.txt
$R cameras --set brightness=200 --set gain=300 > /tmp/set.txt 2>&1
show /tmp/set.txt
check controls-set [ "$(grep -c 'set Brightness = 200$' /tmp/set.txt)" = 8 ]

# Stream 100 epochs from all eight at once.
GRAB="$R grab --format YUYV --size 320x180 --fps 15 --buffers 4 --decode --log-level warn"
$GRAB --epochs 100 > /tmp/grab.txt 2>&1
echo "grab exit $?" >> /tmp/grab.txt
show /tmp/grab.txt
check grab-100 grep -q '^grabbed 100 epochs from 8 cameras' /tmp/grab.txt
check grab-exit grep -q '^grab exit 0' /tmp/grab.txt
check grab-complete grep -q '0 with a camera missing' /tmp/grab.txt
check grab-decoded [ "$(grep -c 'decode failures 0' /tmp/grab.txt)" = 8 ]

# Faults while streaming: drop a tenth of one camera's frames from the start,
# then unplug one camera, break another's stream and flag a frame of a third
# as damaged. Each `rigcal cameras` takes seconds under TCG (ASan builds the
# longest), so the drop rate is set before the grab and the three mid-stream
# faults are injected at once: one after the other, the last could land after
# the grab had ended.
$R cameras --camera "$D" --set percentage_of_dropped_buffers=10 > /tmp/inject.txt 2>&1
$GRAB --epochs 200 --reopen-ms 200 --timeout-s 20 > /tmp/fault.txt 2>&1 &
grab_pid=$!
sleep 3
$R cameras --camera "$B" --set inject_fatal_streaming_error=1 > /tmp/inject-b.txt 2>&1 &
inject_b=$!
$R cameras --camera "$C" --set inject_v4l2_buf_flag_error=1 > /tmp/inject-c.txt 2>&1 &
inject_c=$!
# The setter cannot read a button back from a node that is gone, so its exit
# status is moot; it is retried only if it never reached the control.
for attempt in 1 2 3; do
  $R cameras --camera "$A" --set disconnect=1 > /tmp/inject-a.txt 2>&1
  grep -q 'Disconnect' /tmp/inject-a.txt && break
  cat /tmp/inject-a.txt
  sleep 1
done
wait $inject_b $inject_c
cat /tmp/inject-a.txt /tmp/inject-b.txt /tmp/inject-c.txt >> /tmp/inject.txt
show /tmp/inject.txt
wait $grab_pid
echo "grab exit $?" >> /tmp/fault.txt
show /tmp/fault.txt
check fault-grab-200 grep -q '^grabbed 200 epochs from 8 cameras' /tmp/fault.txt
check fault-exit grep -q '^grab exit 0' /tmp/fault.txt
check disconnect-lost-and-reopened grep -qE "^camera $A: .*lost 1, reopened 1" /tmp/fault.txt
check stream-error-restarted grep -qE "^camera $B: .*io errors [1-9].*restarts [1-9]" /tmp/fault.txt
check error-frame-counted grep -qE "^camera $C: .*error frames [1-9]" /tmp/fault.txt
check drops-counted grep -qE "^camera $D: .*dropped [1-9]" /tmp/fault.txt
check all-streaming-at-end [ "$(grep -c 'NOT STREAMING' /tmp/fault.txt)" = 0 ]

# libcamera through its vimc pipeline handler (a sensor, debayer and scaler
# behind a media controller). Loaded last: its video nodes would otherwise
# show in the V4L2 checks above.
if [ -e /modules/vimc.ko ]; then
  read started _ < /proc/uptime
  check load-vimc insmod /modules/vimc.ko
  # libcamera enumerates through libudev and takes only the devices udevd
  # has initialised, i.e. that have a udev database entry; there is no udevd
  # here, so write the (empty) entries it would.
  mkdir -p /run && mount -t tmpfs tmpfs /run && mkdir -p /run/udev/data
  for node in /sys/bus/media/devices/* /sys/class/video4linux/*; do
    : > /run/udev/data/c$(cat "$node/dev")
  done
  $R cameras --backend libcamera > /tmp/lc-cameras.txt 2>&1
  show /tmp/lc-cameras.txt
  check libcamera-enumerate-vimc grep -q 'vimc.* (libcamera)$' /tmp/lc-cameras.txt
  # libcamera's vimc handler rounds widths down to a multiple of 6.
  $R grab --backend libcamera --format BGR3 --size 480x360 --fps 30 --decode --epochs 30 \
    --log-level warn > /tmp/lc-grab.txt 2>&1
  echo "grab exit $?" >> /tmp/lc-grab.txt
  show /tmp/lc-grab.txt
  check libcamera-grab-30 grep -q '^grabbed 30 epochs from 1 cameras' /tmp/lc-grab.txt
  check libcamera-grab-exit grep -q '^grab exit 0' /tmp/lc-grab.txt
  # Every epoch's frame arrived whole; a few more may have completed while the
  # last epoch was assembled. A guest under TCG on a loaded host may skip a
  # sensor frame now and then: a drop is counted, never an error.
  check libcamera-frames-sane grep -qE '^camera .*: ([3-9][0-9]|[1-9][0-9]{2,}) frames [1-9][0-9.]* fps, dropped [0-9]+, error frames 0, io errors 0, .*lost 0, reopened 0, decode failures 0$' /tmp/lc-grab.txt
  read finished _ < /proc/uptime
  echo "RIGCAL-VIVID libcamera checks ran from ${started} s to ${finished} s of uptime"
else
  echo "RIGCAL-VIVID SKIP libcamera checks: no vimc module in this initramfs"
fi

echo "RIGCAL-VIVID DONE"
poweroff -f
