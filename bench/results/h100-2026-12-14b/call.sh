#!/usr/bin/env bash
# S (main with memory.order = "cells") on the GPU: bench/strip_crossing.sh with the slots'
# order and the cells' in turns (both ranks on every SM; then rank 0 held to 90 % of the
# SMs, rank 1 to 10 %), ncu's full sections of rank 0's kernels at 25M in both orders, the
# vortex's final.csv in both orders (the same bytes), and S's CUDA migration and node-copy
# tests.
set -u
T0=$(date +%s); el() { echo $(( $(date +%s) - T0 )); }
O=$OUT; R=/tmp/o; mkdir -p $R
pack() { (cd $R && tar czf $O/all.tgz .); }
tar -xJf .carry/gpu-s.tar.xz
export LD_LIBRARY_PATH=$PWD/build-gpu/lib OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
s=$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' build-gpu/CMakeCache.txt); [ -e "$s" ] || { mkdir -p "$(dirname "$s")"; ln -s "$PWD" "$s"; }
nvidia-smi --query-gpu=name,memory.total,driver_version,clocks.max.sm --format=csv,noheader | tee $R/device.txt
ORDERS="slots cells" STEPS=300 timeout 150 bash bench/strip_crossing.sh $R/strip build-gpu
echo "t=$(el) strip done"; pack
SPLIT=90 ROUNDS=1 ORDERS="slots cells" STEPS=300 timeout 100 bash bench/strip_crossing.sh $R/strip build-gpu
echo "t=$(el) split done"; pack
KERNELS=1 ROUNDS=0 ORDERS="slots cells" timeout 150 bash bench/strip_crossing.sh $R/strip build-gpu
echo "t=$(el) ncu done"; pack
for o in slots cells; do
  rm -rf /tmp/same-$o
  timeout 60 mpirun --bind-to none -np 2 build-gpu/bin/drift run data/scenes/vortex.toml --backend cuda --set particles.count=200000 \
    --set time.steps=200 --set balance.mode=every --set balance.every=50 --set memory.defrag=interval --set memory.sort_interval=20 \
    --set memory.order=$o --set output.final_csv=final.csv --set output.progress_seconds=0 --out /tmp/same-$o > /tmp/same-$o.log 2>&1 || { echo "same $o FAILED"; tail -3 /tmp/same-$o.log; }
done
cmp -s /tmp/same-slots/final.csv /tmp/same-cells/final.csv && echo "final.csv: same bytes" | tee $R/same.txt || echo "final.csv: DIFFERENT" | tee $R/same.txt
for t in test_migration test_node_copies; do for np in 2 4; do
  timeout 100 mpirun --bind-to none -np $np build-gpu/bin/$t > $R/$t-np$np.log 2>&1; echo "$t np=$np rc=$? $(grep -c 'OK \]' $R/$t-np$np.log) ok"
done; done
echo "t=$(el) tests done"; pack
