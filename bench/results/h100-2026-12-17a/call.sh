#!/usr/bin/env bash
# base (0440039: main before this round) against new (the first level of every cut search
# counting each particle once for all the cuts of its group, and each new column's total
# from it instead of a pass of its own; memory.order = "auto", the cells' order on several
# ranks): the first 1e8 balance in turns (4 ranks, MPS, node copies); base and new writing
# the same final.csv and loads for a balanced vortex; new's CUDA tests (the default order
# now cells on several ranks); the 1 % crossing strip (bench/strip_crossing.sh) with new's
# default order, against the rank alone.
set -u
T0=$(date +%s); el() { echo $(( $(date +%s) - T0 )); }
O=$OUT; R=/tmp/o; mkdir -p $R
pack() { (cd $R && tar czf $O/all.tgz .); }
for t in base new; do tar -xJf .carry/gpu-$t.tar.xz; done
export LD_LIBRARY_PATH=$PWD/build-new/lib OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
for b in build-base build-new; do s=$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' $b/CMakeCache.txt); [ -e "$s" ] || { mkdir -p "$(dirname "$s")"; ln -s "$PWD" "$s"; }; done
nvidia-smi --query-gpu=name,memory.total,driver_version,clocks.max.sm --format=csv,noheader | tee $R/device.txt
. bench/mps.sh
mps_start || exit 1
BAL=(data/scenes/vortex.toml --backend cuda --set particles.count=100000000 --set particles.mean=[0.3,0.7]
     --set particles.sigma=0.08 --set time.steps=3 --set balance.mode=every --set migration.node_copy=on
     --set output.progress_seconds=0)
for round in 1 2; do
  for side in base new; do
    rm -rf /tmp/bal
    DRIFT_TRACE=0.0005 timeout 60 mpirun --bind-to none -np 4 build-$side/bin/drift run "${BAL[@]}" --out /tmp/bal > /tmp/bal.log 2>&1 || { echo "bal $side FAILED"; tail -3 /tmp/bal.log; }
    grep 'drift trace' /tmp/bal.log > $R/balance-1e8-$side-round$round.log; cp /tmp/bal/balance.csv $R/balance-1e8-$side-round$round.csv; cp /tmp/bal/summary.json $R/summary-1e8-$side-round$round.json
    echo "balance $side round $round: $(tail -n +2 /tmp/bal/balance.csv | cut -d, -f1,4,7 | tr '\n' ' ')"
  done
  echo "t=$(el)"; pack
done
SAME=(data/scenes/vortex.toml --backend cuda --set particles.count=1000000 --set time.steps=200 --set balance.mode=every --set balance.every=50 --set output.final_csv=final.csv --set output.progress_seconds=0)
for side in base new; do
  rm -rf /tmp/same-$side; timeout 60 mpirun --bind-to none -np 4 build-$side/bin/drift run "${SAME[@]}" --out /tmp/same-$side > /tmp/same.log 2>&1 || { echo "same $side FAILED"; tail -3 /tmp/same.log; }
  cp /tmp/same-$side/summary.json $R/summary-same-$side.json; cut -d, -f1-5 /tmp/same-$side/balance.csv > $R/loads-same-$side.csv
done
{ cmp /tmp/same-base/final.csv /tmp/same-new/final.csv && echo "base and new: final.csv the same bytes";
  cmp $R/loads-same-base.csv $R/loads-same-new.csv && echo "base and new: the same loads at every step"; } 2>&1 | tee $R/same.txt
echo "t=$(el) same done"; pack
mps_stop
OMP_NUM_THREADS=8 timeout 150 bash bench/gpu_run.sh build-new $R/suite tests; tail -5 $R/suite/tests.log; grep -c FAILED $R/suite/tests.log
echo "t=$(el) tests done"; pack
PER="25000000 100000000" STEPS=300 ROUNDS=2 ORDERS="auto" timeout 200 bash bench/strip_crossing.sh $R/strip build-new
echo "t=$(el) all done"; pack
