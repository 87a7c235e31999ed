#!/usr/bin/env bash
# n1 (the build of -17a: one pass fewer a balance, memory.order = "auto") against n3 (n1 with
# the balancer's bin map loading a particle's fields before its hole test; -17b's n2 also
# had the warp's lanes sharing a bin add once, which bench histogram found slower): the
# first 1e8 balance in turns, in the default order (cells on 4 ranks) and in the slots'
# order (4 ranks, MPS, node copies); n1 and n3 writing the same final.csv and loads; n3's
# CUDA balance and backend tests.
set -u
T0=$(date +%s); el() { echo $(( $(date +%s) - T0 )); }
O=$OUT; R=/tmp/o; mkdir -p $R
pack() { (cd $R && tar czf $O/all.tgz .); }
tar -xJf .carry/gpu-n1.tar.xz && rm -rf build-n1 && mv build-new build-n1; tar -xJf .carry/gpu-n3.tar.xz
export LD_LIBRARY_PATH=$PWD/build-n3/lib OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
for b in build-n1 build-n3; do s=$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' $b/CMakeCache.txt); [ -e "$s" ] || { mkdir -p "$(dirname "$s")"; ln -s "$PWD" "$s"; }; done
ln -sfn build-n3 build-gpu
nvidia-smi --query-gpu=name,memory.total,driver_version,clocks.max.sm --format=csv,noheader | tee $R/device.txt
. bench/mps.sh
mps_start || exit 1
BAL=(data/scenes/vortex.toml --backend cuda --set particles.count=100000000 --set particles.mean=[0.3,0.7]
     --set particles.sigma=0.08 --set time.steps=3 --set balance.mode=every --set migration.node_copy=on
     --set output.progress_seconds=0)
for round in 1 2; do
  for order in auto slots; do for side in n1 n3; do
    rm -rf /tmp/bal
    DRIFT_TRACE=0.0002 timeout 60 mpirun --bind-to none -np 4 build-$side/bin/drift run "${BAL[@]}" --set memory.order=$order --out /tmp/bal > /tmp/bal.log 2>&1 || { echo "bal $side FAILED"; tail -3 /tmp/bal.log; }
    k=$side-$order-round$round
    grep 'drift trace' /tmp/bal.log > $R/balance-1e8-$k.log; cp /tmp/bal/balance.csv $R/balance-1e8-$k.csv; cp /tmp/bal/summary.json $R/summary-1e8-$k.json
    echo "balance $k: $(tail -n +2 /tmp/bal/balance.csv | cut -d, -f1,4,7 | tr '\n' ' ')"
  done; done
  echo "t=$(el)"; pack
done
SAME=(data/scenes/vortex.toml --backend cuda --set particles.count=1000000 --set time.steps=200 --set balance.mode=every --set balance.every=50 --set output.final_csv=final.csv --set output.progress_seconds=0)
for side in n1 n3; do
  rm -rf /tmp/same-$side; timeout 60 mpirun --bind-to none -np 4 build-$side/bin/drift run "${SAME[@]}" --out /tmp/same-$side > /tmp/same.log 2>&1 || { echo "same $side FAILED"; tail -3 /tmp/same.log; }
  cut -d, -f1-5 /tmp/same-$side/balance.csv > $R/loads-same-$side.csv
done
{ cmp /tmp/same-n1/final.csv /tmp/same-n3/final.csv && echo "n1 and n3: final.csv the same bytes";
  cmp $R/loads-same-n1.csv $R/loads-same-n3.csv && echo "n1 and n3: the same loads at every step"; } 2>&1 | tee $R/same.txt
mps_stop
echo "t=$(el) same done"; pack
for t in test_balance:1 test_balance:4 test_balance:6 test_backends:1 test_backends:2; do
  n=${t%%:*}; np=${t##*:}
  OMP_NUM_THREADS=2 timeout 100 mpirun --bind-to none -np $np build-n3/bin/$n --gtest_brief=1 > $R/$n-np$np.log 2>&1; echo "$n np=$np rc=$? $(grep -h 'PASSED\|FAILED  \]' $R/$n-np$np.log | head -3 | tr '\n' ' ')"
done
echo "t=$(el) all done"; pack
