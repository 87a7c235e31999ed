#!/usr/bin/env bash
# h200-2026-12-13aj's balance on an H100, short: the 1e8 balance A E A E A E (4 ranks, MPS,
# node copies, DRIFT_TRACE=0.0005).
set -u
O=$OUT; R=/tmp/o; mkdir -p $R
pack() { (cd $R && tar czf $O/all.tgz .); }
tar -xJf .carry/gpu-e.tar.xz && tar -xJf .carry/gpu-a2.tar.xz
export LD_LIBRARY_PATH=$PWD/build-gpu/lib OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
for b in build-gpu build-a; do s=$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' $b/CMakeCache.txt); [ -e "$s" ] || { mkdir -p "$(dirname "$s")"; ln -s "$PWD" "$s"; }; done
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee $R/device.txt
. bench/mps.sh
mps_start || exit 1
BAL=(data/scenes/vortex.toml --backend cuda --set particles.count=100000000 --set particles.mean=[0.3,0.7]
     --set particles.sigma=0.08 --set time.steps=3 --set balance.mode=every --set migration.node_copy=on
     --set output.progress_seconds=0)
for round in 1 2 3; do
  for side in A E; do
    bin=build-a/bin; [ $side = E ] && bin=build-gpu/bin
    rm -rf /tmp/bal
    DRIFT_TRACE=0.0005 timeout 60 mpirun --bind-to none -np 4 $bin/drift run "${BAL[@]}" --out /tmp/bal > /tmp/bal.log 2>&1 || { echo "bal $side FAILED"; tail -3 /tmp/bal.log; }
    grep 'drift trace' /tmp/bal.log > $R/balance-1e8-$side-round$round.log; cp /tmp/bal/balance.csv $R/balance-1e8-$side-round$round.csv
    echo "balance $side round $round: $(tail -n +2 /tmp/bal/balance.csv | cut -d, -f1,4,7 | tr '\n' ' ')"
    pack
  done
done
mps_stop
pack
