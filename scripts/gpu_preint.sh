#!/usr/bin/env bash
# One GPU call for issue 25's pre-integration and the pending `--quality auto`
# picks: (1) the quality report of supernova 256^3 (generated on the device)
# under the sharp TF docs/quality/sharp_shells.json at 512^2, point samples
# against pre-integrated segments at 1, 2 and 4x the step, both samplers;
# (2) what `render --quality auto` picks on this device for the head CT and
# the ocean series (copied into .gpu/data: ../shared does not travel);
# (3) test_preintegration on the GPU. Setup as scripts/gpu_check.sh (BUILD
# made with -DTVRAY_WITH_OIIO=OFF, the ICD loader in .gpu/lib); results in
# OUT/results.tgz:
#   BUILD=.gpu/build bash scripts/gpu_preint.sh
source "$(dirname "$0")/gpu_env.sh"
R=$OUT/log.txt
CONFIGS=${CONFIGS:-default,step=2,step=4,preintegrated=on,step=2+preintegrated=on,step=4+preintegrated=on,sampler=buffer,sampler=buffer+preintegrated=on,sampler=buffer+step=4+preintegrated=on}
timeout 30 $T devices > "$OUT/devices.txt" 2>&1
data=$(mktemp -d)
timeout 60 $T generate supernova --dims 256,256,256 --steps 1 --out "$data/sn.raw" >> "$R" 2>&1
timeout 200 $T quality "$data/sn.raw" --tf docs/quality/sharp_shells.json --sizes 512x512 --configs "$CONFIGS" \
  --repeat 5 --json "$OUT/quality_sn_sharp.json" > "$OUT/quality_sn_sharp.txt" 2>&1
echo "quality sn sharp rc=$?" >> "$R"
for d in "ct .gpu/data/cranium_ct_256x256x108_uint16.raw" "ocean .gpu/data/ocean_temp_4d_180x90x19x12_uint8.raw"; do
  set -- $d
  timeout 90 $T render "$2" --quality auto --size 512x512 --no-progress --out "$OUT/auto_$1/frame_####.raw" \
    --stats "$OUT/auto_$1.jsonl" > "$OUT/auto_$1.txt" 2>&1
  echo "auto $1 rc=$?" >> "$R"
done
rm -rf "$OUT"/auto_*/
timeout 200 "$BUILD/tests/test_preintegration" > "$OUT/test_preintegration.txt" 2>&1
echo "test_preintegration rc=$?" >> "$R"
