#!/usr/bin/env bash
# Copies this machine's Open MPI (Debian 12's 4.1 with PMIx 4: mpirun, its
# libraries, plugins and help files, about 11 MB) into .gpu/mpi, laid out so
# that OPAL_PREFIX and PMIX_INSTALL_PREFIX relocate it (scripts/gpu_ranks.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
M=.gpu/mpi
A=/usr/lib/x86_64-linux-gnu
rm -rf "$M"
mkdir -p "$M/lib" "$M/usr/bin" "$M/usr/share" "$M$A/openmpi/lib" "$M$A/pmix2/lib"
cp -L /usr/bin/orterun "$M/usr/bin/mpirun"
cp -L /usr/bin/orted "$M/usr/bin/"
cp -rL "$A/openmpi/lib/openmpi3" "$M$A/openmpi/lib/"
cp -rL "$A/pmix2/lib/pmix" "$M$A/pmix2/lib/"
cp -r "$A/pmix2/share" "$M$A/pmix2/"
cp -r /usr/share/openmpi "$M/usr/share/"
for l in libopen-rte.so.40 libopen-pal.so.40 libmpi.so.40 libmpi_cxx.so.40 libhwloc.so.15 libevent_core-2.1.so.7 \
         libevent_pthreads-2.1.so.7 libudev.so.1; do
  cp -L "/lib/x86_64-linux-gnu/$l" "$M/lib/"
done
cp -L "$A/pmix2/lib/libpmix.so.2" "$M/lib/"
du -sh "$M"
