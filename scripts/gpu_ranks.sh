#!/usr/bin/env bash
# Ranks on a GPU machine (issue 27): one render of a generated lambda2 series
# over the last rank count of RANKS against one process, frames compared byte
# for byte, then `tvray bench --ranks RANKS` for the parallel efficiency. The
# device machines have no Open MPI: scripts/gpu_mpi_carry.sh copies this
# machine's into .gpu/mpi, which travels with the build.
#   single GPU (ranks share it):  BUILD=.gpu/build bash scripts/gpu_ranks.sh
#   issue 27's multi-GPU figure:  BUILD=.gpu/build DIMS=529 STEPS=80 RANKS=1,2,4,8 REPEAT=1 bash scripts/gpu_ranks.sh
#   (47 GB of steps: a bench run per rank count after a warm-up; REPEAT=1 keeps it near 8 minutes)
# Not yet run on a device machine (none could be started when it was written).
source "$(dirname "$0")/gpu_env.sh"
M=$PWD/.gpu/mpi
export OPAL_PREFIX=$M/usr PMIX_INSTALL_PREFIX=$M/usr/lib/x86_64-linux-gnu/pmix2 PATH=$M/usr/bin:$PATH
export LD_LIBRARY_PATH=$M/lib:$LD_LIBRARY_PATH
export OMPI_MCA_btl=self,vader OMPI_MCA_pml=ob1 OMPI_MCA_mtl=^ofi,psm2 OMPI_MCA_osc=^ucx
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
DIMS=${DIMS:-192} STEPS=${STEPS:-24} SIZE=${SIZE:-1024x1024} RANKS=${RANKS:-1,2} REPEAT=${REPEAT:-2}
last=$((STEPS - 1))
N=${RANKS##*,}
D=$(mktemp -d)
{
  mpirun -n 2 --oversubscribe --bind-to none true && echo "mpirun: ok"
  "$T" devices
  "$T" generate lambda2 --dims "$DIMS,$DIMS,$DIMS" --steps "$STEPS" --out "$D/l2_%02d.raw" | tail -1
  "$T" render "$D/l2_%02d.raw" --time "0:$last" --size "$SIZE" --no-progress --out "$D/one/f_####.raw"
  "$T" render "$D/l2_%02d.raw" --time "0:$last" --size "$SIZE" --no-progress --out "$D/many/f_####.raw" --ranks "$N"
  same=0
  for f in "$D"/one/*.raw; do cmp -s "$f" "$D/many/$(basename "$f")" && same=$((same + 1)); done
  echo "frames equal to one process's: $same of $STEPS"
  grep -o '"device":"[^"]*"' "$D/many/stats.jsonl" | sort | uniq -c
  grep -o '"rank":[0-9]*' "$D/many/stats.jsonl" | sort | uniq -c
  "$T" bench "$D/l2_%02d.raw" --time "0:$last" --sizes "$SIZE" --ranks "$RANKS" --repeat "$REPEAT" --json "$OUT/ranks.json"
} > "$OUT/ranks.txt" 2>&1
rm -rf "$D"
