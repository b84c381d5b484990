#!/usr/bin/env bash
# Sets up (Debian packages), builds Release into build/ and runs the Catch2
# suite through ctest on the OpenCL device PoCL provides: the fast tier by
# default (every exactness claim on fewer, well-chosen cameras), the full
# tier (the exhaustive camera sets; what CI runs) with --full. Any other
# argument goes to ctest (e.g. -R test_skip).
set -euo pipefail
cd "$(dirname "$0")/.."
ctest_args=()
for a in "$@"; do
  if [ "$a" = "--full" ]; then export TVRAY_TEST_TIER=full; else ctest_args+=("$a"); fi
done
bash scripts/deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DTVRAY_WITH_OIIO=ON >/dev/null
cmake --build build -j"$jobs"
cd build
echo "tvray tests: ${TVRAY_TEST_TIER:-fast} tier"
ctest --output-on-failure -j"$jobs" "${ctest_args[@]}"
