#!/usr/bin/env bash
# One GPU call for issue 25 (speed against error): the quality report on the
# GPU for supernova and lambda2 (generated at 256^3 on the device, lambda2 at
# its step 25), 512^2, with the GPU's image sampler beside its buffer sampler
# on the same frames (NVIDIA's filter has 8-bit weights), the step, early
# termination and adaptive settings; then what `render --quality auto` picks
# on this device. Setup as scripts/gpu_check.sh (BUILD made with
# -DTVRAY_WITH_OIIO=OFF, the ICD loader in .gpu/lib); results in
# OUT/results.tgz (quality_*.json, their images, auto_*.txt):
#   BUILD=.gpu/build bash scripts/gpu_quality.sh
source "$(dirname "$0")/gpu_env.sh"
R=$OUT/log.txt
CONFIGS=${CONFIGS:-default,sampler=image,sampler=buffer,sampler=buffer+step=2,sampler=image+step=2,step=4,ert=0.99,ert=0.996,ert=1,structure=naive}
timeout 30 $T devices > "$OUT/devices.txt" 2>&1
data=$(mktemp -d)
timeout 60 $T generate supernova --dims 256,256,256 --steps 1 --out "$data/sn.raw" >> "$R" 2>&1
timeout 90 $T generate lambda2 --dims 256,256,256 --time 25:25 --out "$data/l2_%02d.raw" >> "$R" 2>&1
for d in "sn $data/sn.raw" "l2 $data/l2_25.raw"; do
  set -- $d
  timeout 150 $T quality "$2" --sizes 512x512 --configs "$CONFIGS" --repeat 5 \
    --json "$OUT/quality_$1.json" --images "$OUT/images_$1" > "$OUT/quality_$1.txt" 2>&1
  echo "quality $1 rc=$?" >> "$R"
  timeout 60 $T render "$2" --quality auto --size 512x512 --no-progress --out "$OUT/auto_$1/frame.raw" \
    > "$OUT/auto_$1.txt" 2>&1
  echo "auto $1 rc=$?" >> "$R"
done
