#!/usr/bin/env bash
# One GPU call for issue 40 (streaming): lambda2 529^3, steps 25-45 (592 MB a
# step; the suite generates them into data/generated/gpu_series/ the first
# time), at 1024^2:
#   1. the playback bench (scripts/suites/gpu_playback.json): a plain read and
#      the fastest parallel read of each step, one step's upload, the series
#      streamed with residency off and on;
#   2. `tvray render` of the 21 steps with .raw frames written, this build and
#      (OLD, a release's GPU build) the one before, one after the other, whole-run wall
#      clocks, frames compared byte for byte;
#   3. the same steps resident, --loop 5, frames written, compared with 2.;
#   4. tests/test_stream on the GPU (if built), but its command-line cases.
# Setup as scripts/gpu_check.sh (BUILD made with -DTVRAY_WITH_OIIO=OFF, the
# ICD loader in .gpu/lib); results in OUT/results.tgz:
#   OLD=.gpu/tvray_release BUILD=.gpu/build bash scripts/gpu_playback.sh
source "$(dirname "$0")/gpu_env.sh"
R=$OUT/log.txt
OLD=${OLD:-}
S=data/generated/gpu_series/l2_529_%02d.raw
elapsed() { awk -v a="$1" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.2f", b - a }'; }
timeout 30 $T devices > "$OUT/devices.txt" 2>&1
t0=$EPOCHREALTIME
timeout 300 $T bench --suite "$(dirname "$0")/suites/gpu_playback.json" --json "$OUT/playback.json" \
  > "$OUT/playback.txt" 2>&1
echo "playback suite rc=$? $(elapsed "$t0") s" >> "$R"
cat data/generated/gpu_series/l2_529_*.raw > /dev/null 2>&1  # the page cache, as the bench found it
t0=$EPOCHREALTIME; dd if=data/generated/gpu_series/l2_529_30.raw of=/dev/null bs=16M 2>> "$R"
echo "dd one step $(elapsed "$t0") s" >> "$R"
render() {  # NAME BINARY ARGS...: one whole run, wall clock from the shell
  local name=$1 bin=$2; shift 2
  rm -rf "/tmp/frames_$name"
  local t=$EPOCHREALTIME
  timeout 150 "$bin" render "$S" --time 25:45 --size 1024x1024 --out "/tmp/frames_$name/f_####.raw" \
    --stats "$OUT/stats_$name.jsonl" --no-progress "$@" > "$OUT/render_$name.txt" 2>&1
  echo "render $name rc=$? wall $(elapsed "$t") s" >> "$R"
}
same() {  # A B: frames of run A against run B
  local n=0 d=0 f
  for f in /tmp/frames_$1/f_*.raw; do
    n=$((n + 1)); cmp -s "$f" "/tmp/frames_$2/$(basename "$f")" || d=$((d + 1))
  done
  echo "frames $1 vs $2: $n compared, $d differ" >> "$R"
}
render new "$T"
if [ -n "$OLD" ]; then render old "$OLD"; same new old; fi
render loop "$T" --loop 5 --resident on
same loop new
if [ -x "$BUILD/tests/test_stream" ]; then
  # Its temporaries go under the build folder's path here (issue 39); the
  # command-line cases need the tvray of that path, so they stay on PoCL.
  mkdir -p "$(grep -ao '[[:print:]]*/test-tmp/test_stream' "$BUILD/tests/test_stream" | head -1)"
  timeout 150 "$BUILD/tests/test_stream" "~[cli]" > "$OUT/test_stream.txt" 2>&1
  echo "test_stream rc=$?" >> "$R"
fi
