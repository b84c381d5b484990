#!/usr/bin/env bash
# One GPU call for issue 24 (kd-tree adaptation, local rebuild, safe, auto,
# window): the series benchmark of scripts/suites/gpu_series.json (lambda2
# 529^3, steps 25-45, 1024^2, every update policy beside naive, the macrocell
# DDA and the distance map rebuilt per step; the suite generates the steps
# into data/generated/gpu_series/ the first time), then test_kd_adapt on the
# GPU. Setup as scripts/gpu_check.sh (BUILD made with -DTVRAY_WITH_OIIO=OFF,
# the ICD loader in .gpu/lib); results in OUT/results.tgz:
#   BUILD=.gpu/build bash scripts/gpu_series.sh
source "$(dirname "$0")/gpu_env.sh"
R=$OUT/log.txt
timeout 30 $T devices > "$OUT/devices.txt" 2>&1
timeout 420 $T bench --suite "$(dirname "$0")/suites/gpu_series.json" --json "$OUT/series.json" \
  --time-limit 360 > "$OUT/bench.txt" 2>&1
echo "series suite rc=$?" >> "$R"
timeout 60 "$BUILD/tests/test_kd_adapt" > "$OUT/test_kd_adapt.txt" 2>&1
echo "test_kd_adapt rc=$?" >> "$R"
