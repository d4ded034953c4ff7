#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Installs the dependencies, builds rigcal with warnings as errors and runs the
# whole test suite through ctest; with RIGCAL_TEST_SANITIZERS=1, then the same
# suite under ASan + UBSan (a second full build: CI, on 2 cores, leaves it
# out to stay within its 45 minutes). Then each libFuzzer target (clang,
# ASan + UBSan) runs for RIGCAL_FUZZ_SECONDS (3; 0 skips them).
set -euo pipefail
cd "$(dirname "$0")/.."

./scripts/install-deps.sh
jobs=$(nproc)

cmake --preset ci
cmake --build --preset ci -j "$jobs"
ctest --preset ci -j "$jobs"

if [ "${RIGCAL_TEST_SANITIZERS:-0}" != "0" ]; then
  cmake --preset asan
  cmake --build --preset asan -j "$jobs"
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
    ctest --preset asan -j "$jobs"
fi

fuzz_seconds=${RIGCAL_FUZZ_SECONDS:-3}
if [ "$fuzz_seconds" != "0" ]; then
  ./scripts/fuzz.sh "$fuzz_seconds"
fi
