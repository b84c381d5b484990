#!/usr/bin/env bash
# Sets up (Debian packages), builds Release into build/, generates the default
# time series into data/generated/ and renders it into out/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DTVRAY_WITH_OIIO=ON >/dev/null
cmake --build build -j"$jobs" --target tvray
data=data/generated/blobs_96x96x96x8_uint8.raw
if [ ! -f "$data" ]; then
  build/tvray generate blobs --dims 96,96,96 --steps 8 --seed 1 --out "$data"
fi
build/tvray render "$data" --tf blobs --size 512x512 --orbit-step 6 --out out/demo/blobs_####.png --force "$@"
echo "demo: images are in $(pwd)/out/demo/ (blobs_0000.png ... blobs_0007.png), per-frame stats in out/demo/stats.jsonl"
