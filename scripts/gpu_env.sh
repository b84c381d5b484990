# Sourced by the gpu_*.sh scripts: the environment of a GPU machine that has
# NVIDIA's OpenCL driver but no registered ICD and no OpenImageIO, CLI11 or
# Catch2. Uses a build made elsewhere with -DTVRAY_WITH_OIIO=OFF (BUILD,
# default build-gpu) and the ICD loader copied into .gpu/lib.
# The device returns at most 8 files, so everything is written into a work
# folder and packed into OUT/results.tgz when the script exits (also on a
# timeout's SIGTERM).
set -u
BUILD=${BUILD:-build-gpu}
RESULTS=${OUT:-out/gpu}
mkdir -p "$RESULTS"
OUT=$(mktemp -d)
trap 'exit 124' TERM
trap 'tar czf "$RESULTS/results.tgz" -C "$OUT" .' EXIT
export LD_LIBRARY_PATH="$PWD/.gpu/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
# A build with MPI (the default where Open MPI is installed) needs its
# libraries: scripts/gpu_mpi_carry.sh puts them into .gpu/mpi/lib.
if [ -d "$PWD/.gpu/mpi/lib" ]; then export LD_LIBRARY_PATH="$PWD/.gpu/mpi/lib:$LD_LIBRARY_PATH"; fi
icd=$(mktemp -d)
echo "${NVIDIA_OPENCL:-/usr/lib/libnvidia-opencl.so.1}" > "$icd/nvidia.icd"
export OCL_ICD_VENDORS="$icd"
export POCL_CACHE_DIR=$(mktemp -d)
T=$BUILD/tvray
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader > "$OUT/gpu.txt" 2>&1
