#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Fails, naming the files, when a C++ source of the tree is not formatted as
# .clang-format says. ctest runs it (test `clang_format`); fix with
#   clang-format -i FILE...
set -euo pipefail
root="${1:-$(cd "$(dirname "$0")/.." && pwd)}"
if ! command -v clang-format >/dev/null; then
  echo "check-format: clang-format not found (scripts/install-deps.sh installs it)"
  exit 1
fi
cd "$root"
bad=()
while IFS= read -r -d '' f; do
  clang-format --dry-run -Werror "$f" >/dev/null 2>&1 || bad+=("$f")
done < <(find util image calib capture engine web tools tests bench \( -name '*.cpp' -o -name '*.h' \) -print0 | sort -z)
if [ ${#bad[@]} -gt 0 ]; then
  echo "check-format: ${#bad[@]} files differ from .clang-format (clang-format -i them): ${bad[*]}"
  exit 1
fi
echo "check-format: every C++ file is formatted"
