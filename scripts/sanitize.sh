#!/usr/bin/env bash
# The ASan + UBSan stage: builds the library and the host-side tests
# (tests/CMakeLists.txt's TVRAY_HOST_TESTS) with -DTVRAY_SANITIZE=ON into
# build-san/ and runs them through ctest. Any sanitizer report fails the run:
# UBSan does not recover, ASan checks leaks at exit. No OpenCL device is used.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc 2>/dev/null || echo 2)
start=$(date +%s)
# -O1 -g1 (line tables for the reports): 2.4x faster to compile than -O2 -g
# (host/bench/structure_bench.cpp: 36 s against 88 s here), and what ASan recommends.
cmake -S . -B build-san -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g1" -DTVRAY_SANITIZE=ON \
  -DTVRAY_WITH_OIIO=OFF >/dev/null
cmake --build build-san -j"$jobs" --target host_tests
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1}
cd build-san
ctest --output-on-failure -j"$jobs" "$@"
echo "sanitize.sh: ASan + UBSan host-side tests passed in $(( $(date +%s) - start )) s"
