#!/usr/bin/env bash
# One GPU call for issue 22 (exact classification, PoCL speed work), same
# setup as scripts/gpu_baseline.sh (BUILD made elsewhere with -DTVRAY_WITH_OIIO=OFF,
# the ICD loader in .gpu/lib; results in OUT/results.tgz):
#   1. the structures against naive on blobs 256^3 under a ramp from 0 and
#      on the flower 512^3 at 1024^2, kernels/ loaded from disk
#      (TVRAY_KERNEL_DIR); where the folder BEFORE exists (default
#      .gpu/kernels_before, e.g. `git archive REV kernels | tar -x`), its
#      kernels too, interleaved in two rounds: a before/after in one call;
#   2. the step pipeline on a 20-step lambda2 192^3 series at 512^2
#      (--structure auto, kdtree, naive): per-step stats records;
#   3. the exactness tests on the GPU: test_classify, test_emptiness_grid and
#      test_ess (every structure bitwise naive, both samplers).
source "$(dirname "$0")/gpu_env.sh"
R=$OUT/log.txt
BEFORE=${BEFORE:-.gpu/kernels_before}
data=$(mktemp -d)
timeout 60 $T devices > "$OUT/devices.txt" 2>&1
timeout 60 $T generate blobs --dims 256,256,256 --steps 8 --seed 5 --time 7:7 --out "$data/blobs_%d.raw" >> "$R" 2>&1
timeout 60 $T generate flower --dims 512,512,512 --out "$data/flower.raw" >> "$R" 2>&1
BENCH="--sizes 1024x1024 --orbit 2 --repeat 5 --build-repeat 1 --structures naive,kdtree,macrocell,distmap
       --traversals stack,dda,leap --max-depths 24 --node-layouts compact2 --slab-searches summed --mixed-leaves dda"
kinds="after"; [ -d "$BEFORE" ] && kinds="before after"
for round in 1 2; do
  for k in $kinds; do
    dir=$BEFORE; [ $k = after ] && dir=kernels
    echo "== round $round $k ($dir)" >> "$OUT/bench.txt"
    TVRAY_KERNEL_DIR=$dir timeout 90 $T bench "$data/blobs_7.raw" --tf grayscale $BENCH >> "$OUT/bench.txt" 2>&1
    TVRAY_KERNEL_DIR=$dir timeout 90 $T bench "$data/flower.raw" $BENCH >> "$OUT/bench.txt" 2>&1
  done
done
# The step pipeline on a 20-step series: per-step phases and the share of
# the next step's read and upload hidden behind the current one (stats
# records), for the default --structure auto, the kd-tree and naive.
timeout 60 $T generate lambda2 --dims 192,192,192 --steps 20 --out "$data/l2_%02d.raw" >> "$R" 2>&1
for s in auto kdtree naive; do
  timeout 60 $T render "$data/l2_%02d.raw" --time 0:19 --size 512x512 --structure $s --no-progress \
    --out "$data/l2_$s/f_####.raw" --stats "$OUT/pipeline_$s.jsonl" >> "$R" 2>&1
  echo "pipeline $s rc=$?" >> "$R"
done
for t in test_classify test_emptiness_grid test_ess; do
  timeout 240 "$BUILD/tests/$t" > "$OUT/$t.txt" 2>&1
  echo "$t rc=$?" >> "$R"
done
