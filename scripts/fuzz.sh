#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz (clang, ASan + UBSan) into
# build-fuzz/ and runs each in turn on its seed corpus: until 10^6 executions
# or SECONDS (default 600) per target, whichever comes first. Prints per target
# the executions, libFuzzer's final coverage (cov: edges, ft: features), the
# time and the crash files it left in build-fuzz/crashes/TARGET/.
#   scripts/fuzz.sh [SECONDS] [TARGET...]    e.g. scripts/fuzz.sh 60 fuzz_nrrd
# Seeds: tests/fuzz/corpus/NAME/ plus, where a normal build ran the tests,
# the small files they wrote under build/test-tmp/. Each target's working
# corpus (build-fuzz/corpus/TARGET/) grows from run to run.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-600}
shift || true
runs=${FUZZ_RUNS:-1000000}
have_libfuzzer() {
  echo 'extern "C" int LLVMFuzzerTestOneInput(const char*, unsigned long) { return 0; }' |
    clang++ -x c++ -fsanitize=fuzzer - -o /dev/null 2>/dev/null
}
if ! have_libfuzzer; then  # install what it needs, as scripts/deps.sh does for the build
  bash scripts/deps.sh
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  echo "fuzz.sh: installing clang libclang-rt-14-dev" >&2
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends clang libclang-rt-14-dev >/dev/null ||
    { $SUDO apt-get update -q >/dev/null && DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q \
        --no-install-recommends clang libclang-rt-14-dev >/dev/null; }
fi
if ! have_libfuzzer; then
  echo "fuzz.sh: clang++ with libFuzzer is needed (Debian 12: apt-get install clang libclang-rt-14-dev)" >&2
  exit 1
fi
cmake -S . -B build-fuzz -DTVRAY_FUZZ=ON -DTVRAY_BUILD_TESTS=OFF -DTVRAY_WITH_OIIO=OFF \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ >/dev/null
cmake --build build-fuzz --target fuzz_targets -j"$(nproc 2>/dev/null || echo 2)"

# The volume targets write their input as files for every execution: in
# memory where possible, in a folder of this run's own, removed at the end.
shm=/tmp
if [ -d /dev/shm ] && [ -w /dev/shm ]; then shm=/dev/shm; fi
TMPDIR=$(mktemp -d "$shm/tvray-fuzz.XXXXXX")
export TMPDIR
trap 'rm -rf "$TMPDIR"' EXIT
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  for f in build-fuzz/fuzz/fuzz_*; do targets+=("$(basename "$f")"); done
fi

# Files the tests wrote, by the target that parses them (small ones only).
test_files() {
  local dirs=() pattern=()
  case "$1" in
    fuzz_nrrd) dirs=(test_volume_io); pattern=(-name '*.nrrd' -o -name '*.nhdr') ;;
    fuzz_nifti) dirs=(test_nifti test_volume_io); pattern=(-name '*.nii' -o -name '*.nii.gz' -o -name '*.hdr') ;;
    fuzz_sidecar) dirs=(test_volume_io); pattern=(-name '*.json') ;;
    fuzz_transfer_function) dirs=(test_transfer_function test_shading); pattern=(-name '*.json') ;;
    fuzz_camera) dirs=(test_camera test_cli); pattern=(-name '*cam*.json') ;;
    *) return 0 ;;
  esac
  for d in "${dirs[@]}"; do
    [ -d "build/test-tmp/$d" ] && find "build/test-tmp/$d" -type f -size -8k \( "${pattern[@]}" \)
  done
  return 0
}

failed=0
printf '%-24s %10s %7s %7s %6s %s\n' target executions cov ft secs crashes
for t in "${targets[@]}"; do
  name=${t#fuzz_}
  corpus=build-fuzz/corpus/$t
  crashes=build-fuzz/crashes/$t
  mkdir -p "$corpus" "$crashes"
  [ -d "tests/fuzz/corpus/$name" ] && cp -n tests/fuzz/corpus/"$name"/* "$corpus"/ 2>/dev/null || true
  while IFS= read -r f; do cp -n "$f" "$corpus/test_$(basename "$f")"; done < <(test_files "$t")
  log=build-fuzz/$t.log
  start=$(date +%s)
  rc=0
  "build-fuzz/fuzz/$t" "$corpus" -runs="$runs" -max_total_time="$seconds" -max_len=4096 -timeout=10 \
    -print_final_stats=1 -artifact_prefix="$crashes/" >"$log" 2>&1 || rc=$?
  secs=$(( $(date +%s) - start ))
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  last=$(grep -E '^#[0-9]+' "$log" | tail -1 || true)
  cov=$(echo "$last" | sed -n 's/.* cov: \([0-9]*\).*/\1/p')
  ft=$(echo "$last" | sed -n 's/.* ft: \([0-9]*\).*/\1/p')
  found=$(find "$crashes" -type f | wc -l)
  printf '%-24s %10s %7s %7s %6s %s\n' "$t" "${execs:-?}" "${cov:-?}" "${ft:-?}" "$secs" "$found"
  if [ "$rc" -ne 0 ]; then
    failed=1
    echo "  $t stopped (exit $rc); see $log:" >&2
    grep -E 'ERROR|SUMMARY|invariant|error message|uncaught|deadly' "$log" | head -5 | sed 's/^/    /' >&2
  fi
done
exit "$failed"
