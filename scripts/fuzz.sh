#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Builds the libFuzzer targets (clang, -fsanitize=fuzzer,address,undefined;
# the "fuzz" preset) and runs each for SECONDS over its seed corpus in
# tests/fuzz/corpus/<target>/. Prints one line per target,
#   NAME: N runs, 0 crashes
# and exits non-zero when any target crashed, leaked, timed out or ran out of
# memory; the input that did it is saved under build/fuzz/artifacts/ (copy it
# into tests/fuzz/crashes/<target>/ once fixed: ctest replays those).
#
# usage: scripts/fuzz.sh SECONDS [TARGET...]   (FUZZ_JOBS: build jobs, nproc)
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=${1:?usage: scripts/fuzz.sh SECONDS [TARGET...]}
shift
# Target name -> executable; the image reader is fuzzed once per format.
declare -A exe=(
  [field]=fuzz_field [epoch_json]=fuzz_epoch_json [detections]=fuzz_detections
  [result]=fuzz_result [result_export]=fuzz_result_export [residuals]=fuzz_residuals
  [daemon_config]=fuzz_daemon_config [control_socket]=fuzz_control_socket
  [image_png]=fuzz_image [image_jpeg]=fuzz_image [image_pgm]=fuzz_image
)
order=(field epoch_json detections result result_export residuals daemon_config image_png image_jpeg
  image_pgm control_socket)
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=("${order[@]}")
for t in "${targets[@]}"; do
  [ -n "${exe[$t]:-}" ] || { echo "fuzz: unknown target '$t' (${order[*]})" >&2; exit 2; }
done

mkdir -p build
log=build/fuzz-build.log
cmake --preset fuzz >"$log" 2>&1 || { tail -30 "$log" >&2; exit 1; }
needed=$(for t in "${targets[@]}"; do echo "${exe[$t]}"; done | sort -u)
# shellcheck disable=SC2086
cmake --build --preset fuzz -j "${FUZZ_JOBS:-$(nproc)}" --target $needed >>"$log" 2>&1 ||
  { tail -30 "$log" >&2; exit 1; }

work=build/fuzz/run
artifacts=build/fuzz/artifacts
mkdir -p "$artifacts"
failed=0
for t in "${targets[@]}"; do
  # The seeds stay as they are; what the fuzzer finds grows a scratch copy.
  rm -rf "$work/$t"
  mkdir -p "$work/$t"
  cp -r "tests/fuzz/corpus/$t/." "$work/$t/"
  log="$work/$t.log"
  status=0
  ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=1 UBSAN_OPTIONS=print_stacktrace=1 \
    "build/fuzz/tests/fuzz/${exe[$t]}" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
    -max_len=65536 -print_final_stats=1 -close_fd_mask=1 -artifact_prefix="$artifacts/$t-" \
    "$work/$t" >"$log" 2>&1 || status=$?
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  crashes=0
  if [ "$status" -ne 0 ]; then
    crashes=1
    failed=1
  fi
  echo "$t: ${runs:-0} runs, $crashes crashes"
  if [ "$status" -ne 0 ]; then
    grep -E "ERROR: |SUMMARY: |Test unit written to|runtime error" "$log" | head -5 | sed 's/^/  /' >&2
  fi
done
exit $failed
