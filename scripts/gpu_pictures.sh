#!/usr/bin/env bash
# One GPU call after issue 36 (pictures): the render kernels' row bands
# (Ctrl-C within a frame) must leave a one-band frame as fast as before, so
# the structure bench of the release before (OLD, default
# .gpu/tvray_release) and of this build alternate in one call; then the
# device-side checks of the new kernels: banded frames bitwise equal one
# launch, the value histogram against the host's counts, oriented volumes,
# the render parameter layout; and Ctrl-C inside a large frame.
# BUILD (default .gpu/build) is a -DTVRAY_WITH_OIIO=OFF -DTVRAY_WITH_MPI=OFF
# build made elsewhere, the ICD loader and zlib in .gpu/lib.
source "$(dirname "$0")/gpu_env.sh"
OLD=${OLD:-.gpu/tvray_release}
BUILD_DIR=$(cd "$BUILD" && pwd)
$T devices > "$OUT/devices.txt" 2>&1
$T generate lambda2 --dims 256,256,256 --steps 1 --out /tmp/l2_256x256x256_float32.raw > /dev/null 2>&1
$T generate blobs --dims 256,256,256 --steps 1 --out /tmp/blobs_256x256x256_uint8.raw > /dev/null 2>&1
for round in 1 2; do
  for which in old new; do
    bin=$T; [ $which = old ] && bin=$OLD
    for vol in /tmp/l2_256x256x256_float32.raw /tmp/blobs_256x256x256_uint8.raw; do
      name=$(basename "$vol" .raw)
      $bin bench "$vol" --sizes 1024x1024 --structures naive,kdtree,macrocell --repeat 15 \
        --json "$OUT/bench_${which}_${name}_$round.json" > "$OUT/bench_${which}_${name}_$round.txt" 2>&1
      echo "$which $name round $round rc=$?" >> "$OUT/summary.txt"
    done
  done
done
for t in "test_cancel ~[cli]" "test_histogram ~[cli]" "test_orientation" "test_render"; do
  set -- $t
  start=$(date +%s)
  timeout 120 "$BUILD_DIR/tests/$1" ${2:+"$2"} > "$OUT/$1.txt" 2>&1
  echo "$1 rc=$? $(( $(date +%s) - start )) s: $(tail -2 "$OUT/$1.txt" | tr '\n' ' ')" | tee -a "$OUT/summary.txt"
done
# Ctrl-C inside an 8192^2 frame (4 bands of 4096^2 on a GPU).
$T render /tmp/l2_256x256x256_float32.raw --size 8192x8192 --out "$OUT/cancel/big.raw" --no-progress \
  --build-log > "$OUT/cancel.txt" 2>&1 &
pid=$!
for _ in $(seq 1 200); do grep -q "build" "$OUT/cancel.txt" 2>/dev/null && break; sleep 0.05; done
sleep 1
sent=$(date +%s%N)
kill -INT $pid
wait $pid
rc=$?
echo "cancel: rc=$rc $(( ($(date +%s%N) - sent) / 1000000 )) ms after SIGINT; files: $(ls -A "$OUT/cancel" 2>/dev/null | tr '\n' ' ')" \
  | tee -a "$OUT/summary.txt"
$T render /tmp/l2_256x256x256_float32.raw --size 8192x8192 --out "$OUT/whole/big.raw" --no-progress --stats "$OUT/whole.jsonl" > "$OUT/whole.txt" 2>&1
echo "whole 8192^2 frame rc=$?: $(tail -1 "$OUT/whole.txt")" | tee -a "$OUT/summary.txt"
rm -rf "$OUT/whole" "$OUT/cancel"
