#!/usr/bin/env bash
# E (one migration a balance of counts) against D: E's CUDA tests; the 1e8 balance D E D E;
# then, on E, the crossing step's pieces: one rank's advance with the GPU to itself, the host's
# spans under MPS (a quarter of the SMs each), and ncu kernel times on rank 0 of 2 (time-sliced).
set -u
T0=$(date +%s)
O=$OUT; OUT=/tmp/o; mkdir -p $OUT
pack() { (cd $OUT && tar czf $O/all.tgz .); }
el() { echo $(( $(date +%s) - T0 )); }
mkdir -p /tmp/d && tar xJf .carry/gpu-d.tar.xz -C /tmp/d && tar xJf .carry/gpu-e.tar.xz
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee $OUT/device.txt
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
export LD_LIBRARY_PATH=$PWD/build-gpu/lib
src=$PWD; built_src=$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' build-gpu/CMakeCache.txt)
[ -e "$built_src" ] || { mkdir -p "$(dirname "$built_src")" && ln -s "$src" "$built_src"; }
E=$PWD/build-gpu/bin D=/tmp/d/build-gpu/bin
{
  OMP_NUM_THREADS=2 timeout 100 mpirun -np 4 $E/test_balance --gtest_brief=1 || echo "balance np4 FAILED"
  OMP_NUM_THREADS=4 timeout 100 mpirun -np 2 $E/test_backends --gtest_brief=1 || echo "backends np2 FAILED"
  OMP_NUM_THREADS=2 timeout 120 mpirun -np 4 $E/test_migration --gtest_brief=1 || echo "migration np4 FAILED"
} > $OUT/tests.log 2>&1
grep -E 'PASSED|FAILED|SKIPPED' $OUT/tests.log | sort | uniq -c
echo "t=$(el) tests done"; pack
. bench/mps.sh
mps_start || exit 1
runs=$OUT/runs.jsonl
case_() {  # case_ LABEL BIN NP args...
  local label=$1 bin=$2 np=$3; shift 3
  rm -rf /tmp/drift-run
  if timeout 120 mpirun --bind-to none -np $np $bin/drift run "$@" --out /tmp/drift-run > /tmp/drift-run.log 2>&1; then
    printf '{"label":"%s","np":%d,"summary":%s}\n' "$label" $np "$(tr -d '\n' < /tmp/drift-run/summary.json)" >> $runs
    echo "$label: $(grep -o '"particle_steps_per_second": [0-9.e+]*' /tmp/drift-run/summary.json)"
  else echo "$label FAILED"; tail -5 /tmp/drift-run.log; fi
}
BAL=(data/scenes/vortex.toml --backend cuda --set particles.count=100000000 --set particles.mean=[0.3,0.7]
     --set particles.sigma=0.08 --set time.steps=3 --set balance.mode=every --set migration.node_copy=on
     --set output.progress_seconds=0)
for round in 1 2; do
  for b in D E; do
    bin=$D; [ $b = E ] && bin=$E
    DRIFT_TRACE=0.002 case_ "balance-1e8-$b-round$round" $bin 4 "${BAL[@]}"
    grep 'drift trace' /tmp/drift-run.log > $OUT/balance-1e8-$b-round$round.log; cp /tmp/drift-run/balance.csv $OUT/balance-1e8-$b-round$round.csv
    tail -n +2 /tmp/drift-run/balance.csv | cut -d, -f1,4,7 | tr '\n' ' '; echo
  done
done
echo "t=$(el) balance done"; pack
[ $(el) -gt 250 ] && exit 0
U="data/scenes/uniform.toml --backend cuda --set memory.defrag=auto --set output.progress_seconds=0"
for per in 4194304 25000000; do
  case_ "np1-$per" $E 1 $U --set particles.count=$per --set time.steps=1200 --set time.dt=0.0025
done
mps_stop; sleep 1; export CUDA_MPS_ACTIVE_THREAD_PERCENTAGE=25; mps_start || exit 1
for per in 4194304 25000000; do
  DRIFT_TRACE=0 timeout 60 mpirun --bind-to none -np 4 $E/drift run $U --set particles.count=$((4 * per)) --set time.steps=40 --set time.dt=0.0025 --out /tmp/tr > /tmp/tr.log 2>&1
  grep 'drift trace: rank [01]:' /tmp/tr.log | tail -n 400 > $OUT/trace-sm25-np4-$per.log
done
mps_stop; unset CUDA_MPS_ACTIVE_THREAD_PERCENTAGE
echo "t=$(el) np1, traces done"; pack
for per in 4194304 25000000; do
  for dt in 0.0025 1e-9; do
    [ $(el) -gt 330 ] && break 2
    skip=400; [ $dt = 1e-9 ] && skip=60
    timeout 100 mpirun --bind-to none -np 2 sh -c "if [ \$OMPI_COMM_WORLD_RANK = 0 ]; then exec ncu --launch-skip $skip --launch-count 30 --metrics gpu__time_duration.sum --csv $E/drift run $U --set particles.count=$((2 * per)) --set time.steps=150 --set time.dt=$dt --out /tmp/ncu-run; else exec $E/drift run $U --set particles.count=$((2 * per)) --set time.steps=150 --set time.dt=$dt --out /tmp/ncu-run1; fi" > $OUT/ncu-np2-$per-dt$dt.csv 2> /tmp/ncu.err || tail -3 /tmp/ncu.err
    echo "t=$(el) ncu $per $dt: $(grep -c gpu__time $OUT/ncu-np2-$per-dt$dt.csv) rows"
  done
done
echo "t=$(el) all done"; pack
