#!/usr/bin/env bash
# Smaller blocks for small selections (S) against main (M): S's CUDA tests of the selection and
# the exchange, then ncu of each build's kernels (4.2M and 25M a rank, 1 % crossing).
set -u
O=$OUT; R=/tmp/o; mkdir -p $R
pack() { (cd $R && tar czf $O/all.tgz .); }
mkdir -p /tmp/m && tar -xJf .carry/gpu-m.tar.xz -C /tmp/m && tar -xJf .carry/gpu-s.tar.xz
export LD_LIBRARY_PATH=$PWD/build-gpu/lib OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
s=$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' build-gpu/CMakeCache.txt); [ -e "$s" ] || { mkdir -p "$(dirname "$s")"; ln -s "$PWD" "$s"; }
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee $R/device.txt
{
  OMP_NUM_THREADS=8 timeout 120 build-gpu/bin/test_backends --gtest_brief=1 || echo "backends np1 FAILED"
  OMP_NUM_THREADS=4 timeout 150 mpirun -np 2 build-gpu/bin/test_backends --gtest_brief=1 || echo "backends np2 FAILED"
  for np in 2 4; do OMP_NUM_THREADS=2 timeout 150 mpirun -np $np build-gpu/bin/test_migration --gtest_brief=1 || echo "migration np$np FAILED"; done
} > $R/tests.log 2>&1
grep -E 'PASSED|FAILED' $R/tests.log | sort | uniq -c
pack
KERNELS=1 ROUNDS=0 PER="4194304 25000000" DTS="0.0025" bash bench/ab_crossing.sh /tmp/m/build-gpu build-gpu $R/k 2>&1 | tail -5
pack
