#!/usr/bin/env bash
# The peers' replaced buffers unmapped on a thread beside the exchange (C) against main (M):
# the 1e8 balance M C M C (4 ranks, MPS, node copies, DRIFT_TRACE=0.002), then C's CUDA tests.
set -u
O=$OUT; R=/tmp/o; mkdir -p $R
pack() { (cd $R && tar czf $O/all.tgz .); }
mkdir -p /tmp/m && tar -xJf .carry/gpu-m.tar.xz -C /tmp/m && tar -xJf .carry/gpu-c.tar.xz
export LD_LIBRARY_PATH=$PWD/build-gpu/lib OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
s=$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' build-gpu/CMakeCache.txt); [ -e "$s" ] || { mkdir -p "$(dirname "$s")"; ln -s "$PWD" "$s"; }
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee $R/device.txt
. bench/mps.sh
mps_start || exit 1
BAL=(data/scenes/vortex.toml --backend cuda --set particles.count=100000000 --set particles.mean=[0.3,0.7]
     --set particles.sigma=0.08 --set time.steps=3 --set balance.mode=every --set migration.node_copy=on
     --set output.progress_seconds=0)
for round in 1 2; do
  for side in M C; do
    bin=/tmp/m/build-gpu/bin; [ $side = C ] && bin=build-gpu/bin
    rm -rf /tmp/bal
    DRIFT_TRACE=0.002 timeout 120 mpirun --bind-to none -np 4 $bin/drift run "${BAL[@]}" --out /tmp/bal > /tmp/bal.log 2>&1 || { echo "bal $side FAILED"; tail -3 /tmp/bal.log; }
    grep 'drift trace' /tmp/bal.log > $R/balance-1e8-$side-round$round.log; cp /tmp/bal/balance.csv $R/balance-1e8-$side-round$round.csv
    echo "balance $side round $round: $(tail -n +2 /tmp/bal/balance.csv | cut -d, -f1,6,7 | tr '\n' ' ')"
  done
done
mps_stop
pack
{
  for np in 2 4; do OMP_NUM_THREADS=2 timeout 150 mpirun -np $np build-gpu/bin/test_migration --gtest_brief=1 || echo "migration np$np FAILED"; done
  OMP_NUM_THREADS=4 timeout 150 mpirun -np 4 build-gpu/bin/test_backends --gtest_brief=1 || echo "backends np4 FAILED"
  OMP_NUM_THREADS=2 timeout 150 mpirun -np 4 build-gpu/bin/test_balance --gtest_brief=1 || echo "balance np4 FAILED"
} > $R/tests.log 2>&1
grep -E 'PASSED|FAILED' $R/tests.log | sort | uniq -c
pack
