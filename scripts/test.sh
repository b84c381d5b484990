#!/usr/bin/env bash
# Sets up (Debian packages), builds Release into build/ and runs the whole
# Catch2 suite through ctest on the OpenCL device PoCL provides.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DTVRAY_WITH_OIIO=ON >/dev/null
cmake --build build -j"$jobs"
cd build
ctest --output-on-failure -j"$jobs" "$@"
