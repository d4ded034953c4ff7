#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Installs the dependencies, builds rigcal and runs the main job on the
# embedded default: a virtual 8-camera rig in front of a simulated field.
set -euo pipefail
cd "$(dirname "$0")/.."

./scripts/install-deps.sh
cmake --preset release
# Only what the demo runs: the rigcal program (rigcald's engine is a library
# it links). The tests, fuzz replays, benchmarks and the Python module are
# built by ./scripts/test.sh, or by a whole build (README, Install).
cmake --build --preset release -j "$(nproc)" --target rigcal
exec ./build/release/tools/rigcal/rigcal demo "$@"
