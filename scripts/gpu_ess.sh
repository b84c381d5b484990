#!/usr/bin/env bash
# The empty-space skipping acceptance runs of issue #4 on a GPU machine (same
# setup as scripts/gpu_baseline.sh: a build made elsewhere with
# -DTVRAY_WITH_OIIO=OFF in BUILD, the ICD loader in .gpu/lib):
#   1. thesis 5.1's table at 1024^2 on the flower-like 1024^3 set: naive,
#      octree stack/restart, kd-tree depth 18 and 24 (restart, backtrack,
#      stack; both node layouts; MIXED leaves composited or walked by DDA),
#      macrocell DDA, distance map;
#   2. kd-tree build on the lambda2-like 529^3 set at 64 cells per axis,
#      summed-table against scan slab search;
#   3. the same structures on the real head CT (if .gpu holds it).
# Writes bench JSON and logs into OUT.
source "$(dirname "$0")/gpu_env.sh"
REPEAT=${REPEAT:-5}
CAMS=${CAMS:-4}
$T devices | tee "$OUT/devices.txt"
data=$(mktemp -d)
if [ "${SKIP_TESTS:-0}" != 1 ]; then
  $BUILD/tests/test_ess "[bitwise]" > "$OUT/test_ess_gpu.txt" 2>&1; echo "test_ess rc=$?" >> "$OUT/test_ess_gpu.txt"
  tail -4 "$OUT/test_ess_gpu.txt"
fi
$T generate flower --out "$data/flower.raw" 2>&1 | tail -1
$T bench "$data/flower.raw" --sizes 1024x1024 --max-depths 18,24 --slab-searches summed --orbit $CAMS \
   --repeat $REPEAT --json "$OUT/ess_flower_1024.json" 2>&1 | tee "$OUT/ess_flower_1024.txt"
rm -f "$data/flower.raw"
$T generate lambda2 --time 40:40 --out "$data/l2_%02d.raw" 2>&1 | tail -1
$T bench "$data/l2_40.raw" --structures kdtree --traversals stack --node-layouts box8 --mixed-leaves composite --slab-searches scan,summed \
   --max-depths 14,18,24 --cells-per-axis 64 --sizes 1024x1024 --orbit 1 --repeat 3 --build-repeat 5 \
   --json "$OUT/ess_lambda2_build.json" 2>&1 | tee "$OUT/ess_lambda2_build.txt"
$T bench "$data/l2_40.raw" --sizes 1024x1024 --max-depths 18,24 --slab-searches summed --orbit $CAMS \
   --repeat $REPEAT --json "$OUT/ess_lambda2_1024.json" 2>&1 | tee "$OUT/ess_lambda2_1024.txt"
if [ -f .gpu/cranium_ct_256x256x108_uint16.raw ]; then
  $T bench .gpu/cranium_ct_256x256x108_uint16.raw --tf ct-bone --range 0:4095 --sizes 1024x1024 --max-depths 18,24 \
     --slab-searches summed --orbit $CAMS --repeat $REPEAT --json "$OUT/ess_cranium_1024.json" 2>&1 |
    tee "$OUT/ess_cranium_1024.txt"
fi
rm -rf "$data"
ls -la "$OUT"
