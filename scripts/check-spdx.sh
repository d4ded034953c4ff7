#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Fails, naming the files, when a source file of the tree (C++, CMake, shell,
# Python) lacks the licence's SPDX line in its first three lines (LICENSE:
# Apache-2.0). ctest runs it (test `spdx_headers`). A new file starts with
#   // SPDX-License-Identifier: Apache-2.0     (C++)
#   # SPDX-License-Identifier: Apache-2.0      (the others, after any #! line)
set -euo pipefail
root="${1:-$(cd "$(dirname "$0")/.." && pwd)}"
cd "$root"
bad=()
while IFS= read -r -d '' f; do
  head -n 3 "$f" | grep -q "SPDX-License-Identifier: Apache-2.0" || bad+=("$f")
done < <(find . -path ./build -prune -o -path ./.git -prune -o -type f \
  \( -name '*.cpp' -o -name '*.h' -o -name 'CMakeLists.txt' -o -name '*.cmake' -o -name '*.sh' \
  -o -name '*.py' -o -path ./.ci/run \) -print0 | sort -z)
if [ ${#bad[@]} -gt 0 ]; then
  echo "check-spdx: ${#bad[@]} files lack 'SPDX-License-Identifier: Apache-2.0': ${bad[*]}"
  exit 1
fi
echo "check-spdx: every source file names its licence"
