#!/usr/bin/env bash
# Renders the same frames with two tvray binaries and compares them byte for
# byte: the demo series, the four generated series of the thesis (small),
# the real volumes of ../shared/data when present, and the pocl_smoke bench
# suite (every field but the timings). For checking that a change that
# should not change any pixel (a refactoring) did not.
#   scripts/compare_frames.sh OLD_TVRAY NEW_TVRAY [WORKDIR]
# Prints one line per case and "N same, M differ"; exits 1 if any differs.
set -uo pipefail
old=$(realpath "$1"); new=$(realpath "$2")
root=$(cd "$(dirname "$0")/.." && pwd)
work=${3:-$(mktemp -d)}
mkdir -p "$work/data"
same=0; differ=0
check() {  # NAME: compares $work/old/NAME and $work/new/NAME
  local name=$1
  if diff -rq --exclude=stats.jsonl "$work/old/$name" "$work/new/$name" >/dev/null &&
     [ -n "$(ls -A "$work/new/$name")" ]; then
    echo "same    $name ($(ls "$work/new/$name" | grep -vc stats.jsonl) files)"; same=$((same + 1))
  else
    echo "DIFFER  $name"; diff -rq --exclude=stats.jsonl "$work/old/$name" "$work/new/$name" | head -5; differ=$((differ + 1))
  fi
  # The stats records keep their keys.
  if [ -f "$work/old/$name/stats.jsonl" ]; then
    k_old=$(python3 -c 'import json,sys; print(sorted(set(k for l in open(sys.argv[1]) for k in json.loads(l))))' "$work/old/$name/stats.jsonl")
    k_new=$(python3 -c 'import json,sys; print(sorted(set(k for l in open(sys.argv[1]) for k in json.loads(l))))' "$work/new/$name/stats.jsonl")
    if [ "$k_old" != "$k_new" ]; then echo "DIFFER  $name: stats keys"; differ=$((differ + 1)); fi
  fi
}
render() {  # NAME INPUT ARGS...: renders with both binaries
  local name=$1 input=$2; shift 2
  for side in old new; do
    local bin=$old; [ $side = new ] && bin=$new
    rm -rf "$work/$side/$name"; mkdir -p "$work/$side/$name"
    "$bin" render "$input" --out "$work/$side/$name/frame_####.$ext" --no-progress "$@" 2>"$work/$side/$name.log" ||
      echo "  ($side $name failed: $(tail -1 "$work/$side/$name.log"))"
  done
  check "$name"
}
gen() {  # FILE ARGS...: generated once, by the old binary (the new one must write the same bytes)
  local file=$work/data/$1; shift
  [ -f "$file" ] || "$old" generate "$@" --out "$file" >/dev/null 2>&1
  "$new" generate "$@" --out "$work/data/new_$(basename "$file")" >/dev/null 2>&1
  if cmp -s "$file" "$work/data/new_$(basename "$file")"; then same=$((same + 1)); echo "same    generate $1"
  else differ=$((differ + 1)); echo "DIFFER  generate $1"; fi
}
ext=png
gen blobs_96x96x96x8_uint8.raw blobs --dims 96,96,96 --steps 8 --seed 1
render demo "$work/data/blobs_96x96x96x8_uint8.raw" --tf blobs --size 512x512 --orbit-step 6 --force
ext=raw  # float RGBA: every bit of the render
gen lambda2_64.raw lambda2 --dims 64,64,64 --steps 3
gen supernova_64.raw supernova --dims 64,64,64 --steps 2
gen rt_32.raw rayleigh-taylor --dims 32,32,64 --steps 3
gen flower_64.raw flower --dims 64,64,64 --steps 1
for s in lambda2_64 supernova_64 rt_32 flower_64; do
  render "$s-auto" "$work/data/$s.raw" --size 128x128 --orbit-step 20
  render "$s-naive" "$work/data/$s.raw" --size 128x128 --structure naive
  render "$s-kd-adapt" "$work/data/$s.raw" --size 128x128 --structure kdtree --update adapt
  render "$s-octree" "$work/data/$s.raw" --size 128x128 --structure octree --sampler image --view heat
done
render lambda2-preint "$work/data/lambda2_64.raw" --size 96x96 --preintegrated --shade on
render lambda2-adaptive "$work/data/lambda2_64.raw" --size 96x96 --adaptive bounded
render blobs-boxes "$work/data/blobs_96x96x96x8_uint8.raw" --size 96x96 --structure kdtree --view boxes --time 0:3
real=$root/../shared/data/real
if [ -d "$real" ]; then
  render cranium "$real/cranium_ct_256x256x108_uint16.raw" --tf ct-bone --size 256x256
  render ocean "$real/ocean_temp_4d_180x90x19x12_uint8.raw" --size 192x96 --elevation 60
  render fmri "$real/fmri_example4d_128x96x24x2_uint16.raw" --size 128x128
fi
# The bench suite: every field but timings and the machine's state.
for side in old new; do
  bin=$old; [ $side = new ] && bin=$new
  (cd "$root" && "$bin" bench --suite scripts/suites/pocl_smoke.json --json "$work/$side-suite.json" >/dev/null 2>&1)
done
if python3 - "$work/old-suite.json" "$work/new-suite.json" <<'PY'
import json, sys
timing = ('_ms', 'ms_', 'speedup', 'per_s', 'seconds', 'time', 'date', 'elapsed', 'rss', 'json_path', 'generate_s')
def strip(v):
    if isinstance(v, dict):
        return {k: (sorted(x) if k == 'build_phases' else strip(x))  # phase names; their values are ms
                for k, x in v.items() if not any(t in k for t in timing)}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v
a, b = (strip(json.load(open(p))) for p in sys.argv[1:3])
sys.exit(0 if a == b and a.get('runs') else 1)
PY
then echo "same    bench --suite pocl_smoke (all fields but timings)"; same=$((same + 1))
else echo "DIFFER  bench --suite pocl_smoke"; differ=$((differ + 1)); fi
echo "$same same, $differ differ (work: $work)"
[ "$differ" -eq 0 ]
