#!/usr/bin/env bash
# Runs on a GPU machine that has NVIDIA's OpenCL driver but no OpenImageIO,
# CLI11 or Catch2: uses a build made elsewhere with -DTVRAY_WITH_OIIO=OFF
# (BUILD, default build-gpu) and the ICD loader copied into .gpu/lib.
# Writes the test log, benchmark JSON and comparison frames into OUT.
source "$(dirname "$0")/gpu_env.sh"
# LEAN=1 (little device time left): fewer cameras, no work-group sweep.
cams=4
[ "${LEAN:-0}" = 1 ] && cams=2
$T devices | tee "$OUT/devices.txt"
$BUILD/tests/test_render > "$OUT/test_render_gpu.txt" 2>&1; echo "test_render rc=$?" >> "$OUT/test_render_gpu.txt"
tail -3 "$OUT/test_render_gpu.txt"
$BUILD/tests/test_generate > "$OUT/test_generate_gpu.txt" 2>&1; echo "test_generate rc=$?" >> "$OUT/test_generate_gpu.txt"
tail -2 "$OUT/test_generate_gpu.txt"
data=$(mktemp -d)
$T generate blobs --dims 256,256,256 --steps 1 --out "$data/blobs_256.raw"
$T generate blobs --dims 512,512,512 --steps 1 --out "$data/blobs_512.raw"
$T generate blobs --dims 96,96,96 --steps 8 --seed 1 --out "$data/blobs_96x96x96x8_uint8.raw"
for v in 256 512; do
  $T bench "$data/blobs_$v.raw" --tf blobs --sizes 512x512,1024x1024 --samplers buffer,image --layouts linear,bricked --repeat 5 --orbit $cams \
     --json "$OUT/bench_gpu_$v.json"
done
for l in $([ "${LEAN:-0}" = 1 ] || echo 8x8 16x8 16x16 32x4 32x8 64x2); do
  echo "local size $l"
  $T bench "$data/blobs_512.raw" --tf blobs --sizes 1024x1024 --samplers buffer,image --layouts linear,bricked --repeat 5 --orbit 2 --work-group $l
done > "$OUT/local_size_sweep.txt"
# Generation time per step at the thesis's sizes (first and last step of each series).
gen=$(mktemp -d)
{
  $T generate lambda2 --time 0:79:79 --out "$gen/l2_%02d.raw"
  $T generate supernova --time 0:49:49 --out "$gen/sn_%02d.raw"
  $T generate rayleigh-taylor --out "$gen/rt.raw"
  $T generate flower --out "$gen/flower.raw"
} > "$OUT/generate_gpu.txt" 2>&1
rm -rf "$gen"
# The same frames PoCL renders elsewhere, for the GPU-vs-PoCL difference.
for s in image buffer; do
  $T render "$data/blobs_96x96x96x8_uint8.raw" --time 3:3 --tf blobs --size 512x512 --sampler $s \
     --out "$OUT/blobs_step3_$s.raw" --force --no-progress
  if [ -f .gpu/cranium_ct_256x256x108_uint16.raw ]; then
    $T render .gpu/cranium_ct_256x256x108_uint16.raw --tf ct-bone --range 0:4095 --azimuth 200 --elevation 10 \
       --size 512x512 --sampler $s --out "$OUT/cranium_$s.raw" --force --no-progress
  fi
done
ls -la "$OUT"
