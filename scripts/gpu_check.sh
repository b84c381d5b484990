#!/usr/bin/env bash
# One GPU call for issue 22 (exact classification, PoCL speed work), same
# setup as scripts/gpu_baseline.sh (BUILD made elsewhere with -DTVRAY_WITH_OIIO=OFF,
# the ICD loader in .gpu/lib; results in OUT/results.tgz):
#   1. the bench suite scripts/suites/gpu_check.json: the structures against
#      naive on blobs 256^3 under a ramp from 0 and on the flower 512^3 at
#      1024^2 (the suite generates both into data/generated/gpu_check/ the
#      first time), kernels/ loaded from disk (TVRAY_KERNEL_DIR); where the
#      folder BEFORE exists (default .gpu/kernels_before, e.g.
#      `git archive REV kernels | tar -x`), its kernels too, interleaved in two
#      rounds: a before/after in one call. Each suite call gets BENCH_LIMIT
#      (default 300) seconds shared out and writes suite_ROUND_KIND.json,
#      which keeps the finished runs if the call is cut short (SUITE=FILE
#      runs another suite, e.g. a dry run on a CPU: NVIDIA_OPENCL=libpocl.so.2
#      BUILD=build SUITE=scripts/suites/pocl_smoke.json OUT=/tmp/dry);
#   2. the step pipeline on a 20-step lambda2 192^3 series at 512^2
#      (--structure auto, kdtree, naive): per-step stats records;
#   3. the exactness tests on the GPU: test_classify, test_emptiness_grid and
#      test_skip (every structure bitwise naive, both samplers).
source "$(dirname "$0")/gpu_env.sh"
R=$OUT/log.txt
BEFORE=${BEFORE:-.gpu/kernels_before}
SUITE=${SUITE:-$(dirname "$0")/suites/gpu_check.json}
timeout 60 $T devices > "$OUT/devices.txt" 2>&1
kinds="after"; [ -d "$BEFORE" ] && kinds="before after"
limit=$(( ${BENCH_LIMIT:-300} / (2 * $(echo $kinds | wc -w)) ))
for round in 1 2; do
  for k in $kinds; do
    dir=$BEFORE; [ $k = after ] && dir=kernels
    echo "== round $round $k ($dir)" >> "$OUT/bench.txt"
    TVRAY_KERNEL_DIR=$dir timeout $((limit + 120)) $T bench --suite "$SUITE" --json "$OUT/suite_${round}_$k.json" \
      --time-limit $limit >> "$OUT/bench.txt" 2>&1
    echo "suite round $round $k rc=$?" >> "$R"
  done
done
# The step pipeline on a 20-step series: per-step phases and the share of
# the next step's read and upload hidden behind the current one (stats
# records), for the default --structure auto, the kd-tree and naive.
data=$(mktemp -d)
timeout 60 $T generate lambda2 --dims 192,192,192 --steps 20 --out "$data/l2_%02d.raw" >> "$R" 2>&1
for s in auto kdtree naive; do
  timeout 60 $T render "$data/l2_%02d.raw" --time 0:19 --size 512x512 --structure $s --no-progress \
    --out "$data/l2_$s/f_####.raw" --stats "$OUT/pipeline_$s.jsonl" >> "$R" 2>&1
  echo "pipeline $s rc=$?" >> "$R"
done
for t in test_classify test_emptiness_grid test_skip; do
  timeout 240 "$BUILD/tests/$t" > "$OUT/$t.txt" 2>&1
  echo "$t rc=$?" >> "$R"
done
