#!/usr/bin/env bash
# The empty-space skipping acceptance runs of issue #4 on a GPU machine (same
# setup as scripts/gpu_baseline.sh: a build made elsewhere with
# -DTVRAY_WITH_OIIO=OFF in BUILD, the ICD loader in .gpu/lib), most important
# first, each step under its own timeout so that one call of a few minutes
# brings back what finished (in OUT/results.tgz):
#   0. a sweep of the compositing loop's sample batch (see below);
#   1. thesis 5.1's table at 1024^2 on the flower-like 1024^3 set: naive,
#      octree stack/restart, kd-tree depth 18 and 24 (restart, backtrack,
#      stack; both node layouts; MIXED leaves composited or walked by DDA),
#      macrocell DDA, distance map;
#   2. diagnosis variants of a smaller flower table (see below), group
#      sampling among them;
#   3. test_ess's bitwise identity and test_render on the GPU;
#   3b. kd-tree build on the lambda2-like 529^3 set at 64 cells per axis,
#      summed-table against scan slab search (and the summed search without
#      construct_depth_group, TVRAY_KD_GROUP_NODES=0);
#   4. the flower table with the thesis's inline compositing schedule;
#   5. the same structures on lambda2 and on the real head CT (if .gpu holds it).
# Little device time left: QUICK=1 runs only 0, bar 2's pair (naive and the
# kd-tree, each at its fastest batch) in one process, and group sampling
# (naive at the sweep's fastest batch); LEAN=1 skips 4 and most diagnosis variants;
# DIAGS="NAME ..." picks variants; TESTS=0 skips step 3.
source "$(dirname "$0")/gpu_env.sh"
REPEAT=${REPEAT:-5}
CAMS=${CAMS:-2}
# Dry runs of this script elsewhere (e.g. NVIDIA_OPENCL=libpocl.so.2 on a
# CPU): smaller images and data sets.
SIZE=${SIZE:-1024x1024}
GEN=${GEN:-}
R=$OUT/log.txt
step() { echo "== $(date +%T) $*" | tee -a "$R"; }
timeout 30 $T devices > "$OUT/devices.txt" 2>&1
data=$(mktemp -d)
timeout 60 $T generate flower $GEN --out "$data/flower.raw" >> "$R" 2>&1
[ "${QUICK:-0}" = 1 ] ||
  timeout 60 $T generate lambda2 $GEN --time 40:40 --out "$data/l2_%02d.raw" >> "$R" 2>&1
# The compositing loop's sample batch (README.md, "The longest ray"): a
# sweep on the flower, then every later step runs at the fastest batches
# for the naive renderer and for the kd-tree at depth 24 (TVRAY_SAMPLE_BATCH
# set by hand skips the sweep).
AT_D24="--slab-searches summed --max-depths 24 --sizes $SIZE --orbit $CAMS --repeat $REPEAT --build-repeat 1"
SWEEP="--structures naive,octree,kdtree,macrocell,distmap --traversals restart,stack,dda,leap --node-layouts box8 $AT_D24"
BATCHES=${BATCHES:-"1 2 4 8 16"}
fastest_ms() { # FILE ROW-PATTERN: the fastest render ms of the bench table's rows matching the pattern
  awk -v p="$2" '$1 ~ p { if (m == "" || $4 < m) m = $4 } END { print m }' "$1"
}
fastest_batch() { # ROW-PATTERN: the batch whose fastest row matching the pattern is fastest
  for b in $BATCHES; do
    m=$(fastest_ms "$OUT/batch_$b.txt" "$1"); [ -n "$m" ] && echo "$m $b"
  done | sort -g | head -1 | awk '{ print $2 }'
}
if [ -z "${TVRAY_SAMPLE_BATCH:-}" ]; then
  for b in $BATCHES; do
    step sample batch $b
    TVRAY_SAMPLE_BATCH=$b timeout 60 $T bench "$data/flower.raw" $SWEEP > "$OUT/batch_$b.txt" 2>&1
  done
  bn=$(fastest_batch '^naive$'); bs=$(fastest_batch '^kdtree/.*/24')
  [ -n "$bn" ] && [ -n "$bs" ] && export TVRAY_SAMPLE_BATCH=$bn,$bs
fi
# The diagnosis benches (step 2; QUICK=1 runs group sampling only).
DIAG=$SWEEP # the same configurations as the batch sweep
declare -A DIAG_ENV DIAG_ARGS
# DIAGS="NAME ..." (little device time left) runs only those variants beside
# verbose, the baseline they are compared with.
diag() { # NAME [VAR=VALUE | --bench-option VALUE]... : one diagnosis bench
  local name=$1 envs=() args=(); shift
  [ -n "${DIAGS:-}" ] && [ "$name" != verbose ] && [[ " $DIAGS " != *" $name "* ]] && return 0
  while [ $# -gt 0 ]; do
    case $1 in
      --*) args+=("$1" "$2"); shift 2 ;;
      *) envs+=("$1"); shift ;;
    esac
  done
  DIAG_ENV[$name]="${envs[*]:-}"
  DIAG_ARGS[$name]="${args[*]:-}"
  env ${envs[@]+"${envs[@]}"} timeout 60 $T bench "$data/flower.raw" $DIAG ${args[@]+"${args[@]}"} \
    > "$OUT/diag_$name.txt" 2>&1
}
# Group sampling (kernels/render_ess.cl) at 4 and 2 slots an item (more do not
# fit 48 KiB of local memory beside the kd-stack's stacks), naive at its batch.
diag_group() {
  local nb=${TVRAY_SAMPLE_BATCH%%,*}
  step group sampling
  diag group4 TVRAY_ESS_GROUP=1 TVRAY_SAMPLE_BATCH=${nb:-1},4
  diag group2 TVRAY_ESS_GROUP=1 TVRAY_SAMPLE_BATCH=${nb:-1},2
}
if [ "${QUICK:-0}" = 1 ]; then # a call of about three minutes: the sweep, bar 2's pair, group sampling
  # Bar 2's ratio from one process: naive and the kd-tree each at its
  # fastest batch (the sweep's files hold both at one batch).
  if [ -n "${bn:-}" ] && [ -n "${bs:-}" ] && [ "$bn" != "$bs" ]; then
    step bar at batches $bn,$bs
    timeout 60 $T bench "$data/flower.raw" --structures naive,kdtree --traversals stack --node-layouts box8 $AT_D24 \
      > "$OUT/bar.txt" 2>&1
  fi
  diag_group
  step done; exit 0
fi
echo "sample batch (naive, skipping): ${TVRAY_SAMPLE_BATCH:-defaults}" | tee -a "$R"
FULL="--sizes $SIZE --max-depths 18,24 --slab-searches summed --orbit $CAMS --repeat $REPEAT"
step flower table
timeout 120 $T bench "$data/flower.raw" $FULL --json "$OUT/ess_flower_1024.json" > "$OUT/ess_flower_1024.txt" 2>&1
step flower diagnosis
# Where the time goes: ptxas's registers and spills (build log), the
# traversal without compositing, other kernel sources (developer:
# .gpu/kernels_prev, e.g. an earlier commit's, through TVRAY_KERNEL_DIR; not
# a candidate for the rerun below), the transfer function in __global instead of
# __constant memory, other work-group shapes, capped registers.
kd24_ms() { fastest_ms "$1" '^kdtree/.*/24'; } # FILE: the fastest kd-tree depth-24 render ms
mkdir -p "$OUT/ptx" # the PTX of every kernel at the chosen batches (TVRAY_DUMP_BINARIES)
diag verbose TVRAY_BUILD_LOG=1 TVRAY_BUILD_OPTIONS=-cl-nv-verbose TVRAY_DUMP_BINARIES=$OUT/ptx
diag traversal_only TVRAY_BUILD_OPTIONS=-DTVRAY_ESS_TRAVERSAL_ONLY
[ -d .gpu/kernels_prev ] && diag kernels_prev TVRAY_KERNEL_DIR=.gpu/kernels_prev
diag tf_global TVRAY_BUILD_OPTIONS=-DTVRAY_TF_SPACE=__global
diag regs64 TVRAY_BUILD_OPTIONS=-cl-nv-maxrregcount=64
diag_group
if [ "${LEAN:-0}" != 1 ]; then # LEAN=1 (little device time left): only the variants above
  diag buffer --sampler buffer
  diag no_force_inline TVRAY_BUILD_OPTIONS=-UTVRAY_FORCE_INLINE
  diag local8x8 TVRAY_LOCAL_SIZE=8x8
  diag local32x4 TVRAY_LOCAL_SIZE=32x4
  diag local8x4 TVRAY_LOCAL_SIZE=8x4
  diag regs96 TVRAY_BUILD_OPTIONS=-cl-nv-maxrregcount=96
fi
# The variant with the fastest kd-tree at depth 24 (the bar's row) runs the
# whole flower table again, so one call also measures the best setting.
best=verbose
for name in buffer no_force_inline tf_global local8x8 local32x4 local8x4 regs64 regs96 group4 group2; do
  [ -f "$OUT/diag_$name.txt" ] || continue # not run (LEAN, DIAGS)
  b=$(kd24_ms "$OUT/diag_$best.txt"); c=$(kd24_ms "$OUT/diag_$name.txt")
  [ -n "$c" ] && [ -n "$b" ] && awk -v c="$c" -v b="$b" 'BEGIN { exit !(c < 0.95 * b) }' && best=$name
done
echo "best variant: $best (${DIAG_ENV[$best]} ${DIAG_ARGS[$best]})" | tee -a "$R"
if [ "$best" != verbose ]; then
  env ${DIAG_ENV[$best]} timeout 120 $T bench "$data/flower.raw" $FULL ${DIAG_ARGS[$best]} \
    --json "$OUT/ess_flower_1024_best.json" \
    > "$OUT/ess_flower_1024_best.txt" 2>&1
fi
if [ "${TESTS:-1}" = 1 ]; then # TESTS=0 (little device time left): the bench rows' exact column still compares with naive, at the bench's cameras only
  step tests
  timeout 120 $BUILD/tests/test_ess "[bitwise]" > "$OUT/tests.txt" 2>&1; echo "test_ess rc=$?" >> "$OUT/tests.txt"
  timeout 60 $BUILD/tests/test_render >> "$OUT/tests.txt" 2>&1; echo "test_render rc=$?" >> "$OUT/tests.txt"
fi
step lambda2 build
KB="--structures kdtree --traversals stack --node-layouts box8 --mixed-leaves composite --slab-searches scan,summed
    --max-depths 14,18,24 --cells-per-axis 64 --sizes $SIZE --orbit 1 --repeat 3 --build-repeat 5"
timeout 60 $T bench "$data/l2_40.raw" $KB --json "$OUT/ess_lambda2_build.json" > "$OUT/ess_lambda2_build.txt" 2>&1
TVRAY_KD_GROUP_NODES=0 timeout 60 $T bench "$data/l2_40.raw" $KB >> "$OUT/ess_lambda2_build.txt" 2>&1
if [ "${LEAN:-0}" != 1 ]; then
  step flower inline schedule
  TVRAY_BUILD_OPTIONS=-DTVRAY_ESS_INLINE timeout 120 $T bench "$data/flower.raw" $FULL > "$OUT/ess_flower_1024_inline.txt" 2>&1
fi
rm -f "$data/flower.raw"
step lambda2 and head CT tables
timeout 90 $T bench "$data/l2_40.raw" $FULL --json "$OUT/ess_lambda2_1024.json" > "$OUT/ess_lambda2_1024.txt" 2>&1
if [ -f .gpu/cranium_ct_256x256x108_uint16.raw ]; then
  timeout 90 $T bench .gpu/cranium_ct_256x256x108_uint16.raw --tf ct-bone --range 0:4095 $FULL \
     --json "$OUT/ess_cranium_1024.json" > "$OUT/ess_cranium_1024.txt" 2>&1
fi
step done
rm -rf "$data"
