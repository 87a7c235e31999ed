#!/usr/bin/env bash
# E (D of h200-2026-12-13ah, whose rounds also write the arrivals past the receiver's holes
# straight from the peers' windows, with no arrivals' buffer for them) against main (A) and
# D: E's CUDA migration and node-copy tests, the 1e8 balance A D E three times (4 ranks, MPS,
# node copies, DRIFT_TRACE=0.0005), and final.csv bytes of A, D and E on the vortex (1e6, 4
# ranks, node copies, a balance every 50).
set -u
T0=$(date +%s); el() { echo $(( $(date +%s) - T0 )); }
O=$OUT; R=/tmp/o; mkdir -p $R
pack() { (cd $R && tar czf $O/all.tgz .); }
tar -xJf .carry/gpu-e.tar.xz && tar -xJf .carry/gpu-a2.tar.xz && mkdir -p d && tar -xJf .carry/gpu-d.tar.xz -C d && mv d/build-gpu build-d
export LD_LIBRARY_PATH=$PWD/build-gpu/lib OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
for b in build-gpu build-a build-d; do s=$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' $b/CMakeCache.txt); [ -e "$s" ] || { mkdir -p "$(dirname "$s")"; ln -s "$PWD" "$s"; }; done
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee $R/device.txt
for np in 2 4; do
  timeout 150 mpirun --bind-to none -np $np build-gpu/bin/test_migration > $R/test_migration-np$np.log 2>&1; echo "test_migration np=$np rc=$?"
done
timeout 150 mpirun --bind-to none -np 4 build-gpu/bin/test_backends --gtest_filter='*NodeCopies*' > $R/test_backends-np4.log 2>&1; echo "test_backends np=4 rc=$?"
echo "t=$(el) tests done"; pack
bin_of() { case $1 in A) echo build-a/bin;; D) echo build-d/bin;; E) echo build-gpu/bin;; esac; }
. bench/mps.sh
mps_start || exit 1
BAL=(data/scenes/vortex.toml --backend cuda --set particles.count=100000000 --set particles.mean=[0.3,0.7]
     --set particles.sigma=0.08 --set time.steps=3 --set balance.mode=every --set migration.node_copy=on
     --set output.progress_seconds=0)
for round in 1 2 3; do
  for side in A D E; do
    rm -rf /tmp/bal
    DRIFT_TRACE=0.0005 timeout 120 mpirun --bind-to none -np 4 $(bin_of $side)/drift run "${BAL[@]}" --out /tmp/bal > /tmp/bal.log 2>&1 || { echo "bal $side FAILED"; tail -3 /tmp/bal.log; }
    grep 'drift trace' /tmp/bal.log > $R/balance-1e8-$side-round$round.log; cp /tmp/bal/balance.csv $R/balance-1e8-$side-round$round.csv; cp /tmp/bal/summary.json $R/summary-1e8-$side-round$round.json
    echo "balance $side round $round: $(tail -n +2 /tmp/bal/balance.csv | cut -d, -f1,4,7 | tr '\n' ' ')"
  done
done
echo "t=$(el) balance done"; pack
for side in A D E; do
  rm -rf /tmp/same-$side
  timeout 120 mpirun --bind-to none -np 4 $(bin_of $side)/drift run data/scenes/vortex.toml --backend cuda --set particles.count=1000000 \
    --set time.steps=200 --set balance.mode=every --set balance.every=50 --set migration.node_copy=on \
    --set output.final_csv=final.csv --set output.progress_seconds=0 --out /tmp/same-$side > /tmp/same-$side.log 2>&1 || { echo "same $side FAILED"; tail -3 /tmp/same-$side.log; }
  cp /tmp/same-$side/summary.json $R/summary-same-$side.json
done
for side in D E; do cmp /tmp/same-A/final.csv /tmp/same-$side/final.csv && echo "final.csv: A and $side the same bytes" | tee -a $R/same.txt; done
mps_stop
echo "t=$(el) all done"; pack
