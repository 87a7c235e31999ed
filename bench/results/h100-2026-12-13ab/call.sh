#!/usr/bin/env bash
# Main (B) against the build before this round (A): the 1e8 balance A B A B (4 ranks, MPS,
# node copies, DRIFT_TRACE=0.002), then the crossing step with all SMs shared, A B A B.
set -u
T0=$(date +%s); el() { echo $(( $(date +%s) - T0 )); }
O=$OUT; R=/tmp/o; mkdir -p $R
pack() { (cd $R && tar czf $O/all.tgz .); }
tar -xJf .carry/gpu-m.tar.xz && tar -xJf .carry/gpu-a.tar.xz
export LD_LIBRARY_PATH=$PWD/build-gpu/lib OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
for b in build-gpu build-a; do s=$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' $b/CMakeCache.txt); [ -e "$s" ] || { mkdir -p "$(dirname "$s")"; ln -s "$PWD" "$s"; }; done
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee $R/device.txt
. bench/mps.sh
mps_start || exit 1
BAL=(data/scenes/vortex.toml --backend cuda --set particles.count=100000000 --set particles.mean=[0.3,0.7]
     --set particles.sigma=0.08 --set time.steps=3 --set balance.mode=every --set migration.node_copy=on
     --set output.progress_seconds=0)
for round in 1 2; do
  for side in A B; do
    bin=build-a/bin; [ $side = B ] && bin=build-gpu/bin
    rm -rf /tmp/bal
    DRIFT_TRACE=0.002 timeout 120 mpirun --bind-to none -np 4 $bin/drift run "${BAL[@]}" --out /tmp/bal > /tmp/bal.log 2>&1 || { echo "bal $side FAILED"; tail -3 /tmp/bal.log; }
    grep 'drift trace' /tmp/bal.log > $R/balance-1e8-$side-round$round.log; cp /tmp/bal/balance.csv $R/balance-1e8-$side-round$round.csv
    echo "balance $side round $round: $(tail -n +2 /tmp/bal/balance.csv | cut -d, -f1,4,7 | tr '\n' ' ')"
  done
done
mps_stop
echo "t=$(el) balance done"; pack
ROUNDS=2 NPS=4 PER="4194304 25000000" DTS="0.0025 1e-9" SMS="100" bash bench/ab_crossing.sh build-a build-gpu $R/ab100 2>&1 | tail -20
echo "t=$(el) ab done"; pack
