#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Installs the dependencies, builds rigcal and runs the main job on the
# embedded default: a virtual 8-camera rig in front of a simulated field.
set -euo pipefail
cd "$(dirname "$0")/.."

./scripts/install-deps.sh
cmake --preset release
cmake --build --preset release -j "$(nproc)"
exec ./build/release/tools/rigcal/rigcal demo "$@"
