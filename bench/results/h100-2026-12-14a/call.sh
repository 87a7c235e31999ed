#!/usr/bin/env bash
# H (main: bf5a17f plus decomposition.x_cuts), F (H with the arrivals advanced from their
# records, ArriveThenAdvance) and G (F with the store's arrays not filled when they grow)
# on the GPU, most wanted first: bench/strip_crossing.sh H F (the crossing step of a rank
# with the GPU nearly to itself), ncu's full sections of its kernels at 25M (H, F), the
# first 1e8 balance of A (fed349e), H and G in turns (4 ranks, MPS, node copies,
# DRIFT_TRACE=0.0005), and G's CUDA node-copy and migration tests.
set -u
T0=$(date +%s); el() { echo $(( $(date +%s) - T0 )); }
O=$OUT; R=/tmp/o; mkdir -p $R
pack() { (cd $R && tar czf $O/all.tgz .); }
tar -xJf .carry/gpu-f.tar.xz && tar -xJf .carry/gpu-hh.tar.xz && tar -xJf .carry/gpu-g.tar.xz && tar -xJf .carry/gpu-a2.tar.xz
export LD_LIBRARY_PATH=$PWD/build-gpu/lib OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
for b in build-gpu build-h build-g build-a; do s=$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' $b/CMakeCache.txt); [ -e "$s" ] || { mkdir -p "$(dirname "$s")"; ln -s "$PWD" "$s"; }; done
nvidia-smi --query-gpu=name,memory.total,driver_version,clocks.max.sm --format=csv,noheader | tee $R/device.txt
STEPS=300 timeout 240 bash bench/strip_crossing.sh $R/strip build-h build-gpu
echo "t=$(el) strip done"; pack
KERNELS=1 ROUNDS=0 timeout 150 bash bench/strip_crossing.sh $R/strip build-h build-gpu
echo "t=$(el) ncu done"; pack
. bench/mps.sh
mps_start || exit 1
BAL=(data/scenes/vortex.toml --backend cuda --set particles.count=100000000 --set particles.mean=[0.3,0.7]
     --set particles.sigma=0.08 --set time.steps=3 --set balance.mode=every --set migration.node_copy=on
     --set output.progress_seconds=0)
for round in 1 2; do
  for side in A H G; do
    bin=build-a/bin; [ $side = H ] && bin=build-h/bin; [ $side = G ] && bin=build-g/bin
    rm -rf /tmp/bal
    DRIFT_TRACE=0.0005 timeout 60 mpirun --bind-to none -np 4 $bin/drift run "${BAL[@]}" --out /tmp/bal > /tmp/bal.log 2>&1 || { echo "bal $side FAILED"; tail -3 /tmp/bal.log; }
    grep 'drift trace' /tmp/bal.log > $R/balance-1e8-$side-round$round.log; cp /tmp/bal/balance.csv $R/balance-1e8-$side-round$round.csv
    echo "balance $side round $round: $(tail -n +2 /tmp/bal/balance.csv | cut -d, -f1,4,7 | tr '\n' ' ')"
  done
done
mps_stop
echo "t=$(el) balance done"; pack
for t in test_node_copies test_migration; do for np in 2 4; do
  timeout 100 mpirun --bind-to none -np $np build-g/bin/$t > $R/$t-np$np.log 2>&1; echo "$t np=$np rc=$? $(grep -c 'OK \]' $R/$t-np$np.log) ok"
done; done
echo "t=$(el) tests done"; pack
