#!/usr/bin/env bash
# Main (A) against C: one-off exchanges in rounds through the node buffers, and packed
# records written and read word by word (no byte loop through local memory). The 1e8
# balance A C A C (4 ranks, MPS, node copies, DRIFT_TRACE=0.0005); then bench/ab_crossing.sh
# (final.csv bytes, the crossing step under MPS with 25 % of the SMs a rank, ncu of the kernels).
set -u
T0=$(date +%s); el() { echo $(( $(date +%s) - T0 )); }
O=$OUT; R=/tmp/o; mkdir -p $R
pack() { (cd $R && tar czf $O/all.tgz .); }
tar -xJf .carry/gpu-x.tar.xz && tar -xJf .carry/gpu-a2.tar.xz
export LD_LIBRARY_PATH=$PWD/build-gpu/lib OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
for b in build-gpu build-a; do s=$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' $b/CMakeCache.txt); [ -e "$s" ] || { mkdir -p "$(dirname "$s")"; ln -s "$PWD" "$s"; }; done
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee $R/device.txt
. bench/mps.sh
mps_start || exit 1
BAL=(data/scenes/vortex.toml --backend cuda --set particles.count=100000000 --set particles.mean=[0.3,0.7]
     --set particles.sigma=0.08 --set time.steps=3 --set balance.mode=every --set migration.node_copy=on
     --set output.progress_seconds=0)
for round in 1 2; do
  for side in A C; do
    bin=build-a/bin; [ $side = C ] && bin=build-gpu/bin
    rm -rf /tmp/bal
    DRIFT_TRACE=0.0005 timeout 120 mpirun --bind-to none -np 4 $bin/drift run "${BAL[@]}" --out /tmp/bal > /tmp/bal.log 2>&1 || { echo "bal $side FAILED"; tail -3 /tmp/bal.log; }
    grep 'drift trace' /tmp/bal.log > $R/balance-1e8-$side-round$round.log; cp /tmp/bal/balance.csv $R/balance-1e8-$side-round$round.csv; cp /tmp/bal/summary.json $R/summary-1e8-$side-round$round.json
    echo "balance $side round $round: $(tail -n +2 /tmp/bal/balance.csv | cut -d, -f1,4,7 | tr '\n' ' ')"
  done
done
mps_stop
echo "t=$(el) balance done"; pack
SAME=1 ROUNDS=2 NPS=4 PER="4194304 25000000" DTS="0.0025 1e-9" SMS="25" timeout 330 bash bench/ab_crossing.sh build-a build-gpu $R/ab 2>&1 | tee $R/ab.log | grep -v "^ab-" ; grep -c "^ab-" $R/ab.log
echo "t=$(el) ab done"; pack
KERNELS=1 ROUNDS=0 PER="4194304 25000000" DTS="0.0025 1e-9" timeout 200 bash bench/ab_crossing.sh build-a build-gpu $R/k 2>&1 | tail -5
echo "t=$(el) kernels done"; pack
