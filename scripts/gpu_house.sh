#!/usr/bin/env bash
# One GPU call after issue 41 (the house): the device sees the same kernels
# bit for bit: test_render's shared-struct layouts (tvray_render_params and
# tvray_skip_params) and every test, test_skip's bitwise checks in the full
# tier (every structure and traversal against naive, both samplers) and
# test_kd_adapt; then a render of a generated series with --structure auto.
# BUILD (default .gpu/build) is a -DTVRAY_WITH_OIIO=OFF -DTVRAY_WITH_MPI=OFF
# build made elsewhere, the ICD loader and zlib in .gpu/lib.
source "$(dirname "$0")/gpu_env.sh"
BUILD_DIR=$(cd "$BUILD" && pwd)
$T devices > "$OUT/devices.txt" 2>&1
# test_kd_adapt writes its temporaries under the build folder's path of the
# machine that built it (issue 39).
tmp_root=$(grep -ao '/[[:alnum:]_./+-]*/test-tmp/' "$BUILD/tests/test_kd_adapt" | head -1)
[ -n "$tmp_root" ] && mkdir -p "${tmp_root}test_kd_adapt"
for t in test_render test_kd_adapt test_skip; do
  start=$(date +%s)
  TVRAY_TEST_TIER=full timeout 140 "$BUILD_DIR/tests/$t" > "$OUT/$t.txt" 2>&1
  echo "$t rc=$? $(( $(date +%s) - start )) s: $(tail -2 "$OUT/$t.txt" | tr '\n' ' ')" | tee -a "$OUT/summary.txt"
done
grep -h "skipping renders" "$OUT"/test_skip.txt | tee -a "$OUT/summary.txt"
$T generate lambda2 --dims 96,96,96 --steps 4 --out /tmp/l2_house.raw > /dev/null 2>&1
$T render /tmp/l2_house.raw --size 256x256 --out "$OUT/frames/l2_####.raw" --no-progress > "$OUT/render.txt" 2>&1
echo "render rc=$?: $(tail -1 "$OUT/render.txt")" | tee -a "$OUT/summary.txt"
