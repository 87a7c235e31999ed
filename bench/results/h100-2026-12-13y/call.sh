#!/usr/bin/env bash
# P (exchange overlap) against K (the round before): CUDA tests of P; P overlap on/off bitwise
# on CUDA; crossing A/B K P (and P with overlap off) at 2 and 4 ranks x 4.2M; P's crossing step
# against the same ranks without crossing at 4.2M and 25M a rank; the 1e8 balance.
set -u
T0=$(date +%s)
el() { echo $(( $(date +%s) - T0 )); }
mkdir -p /tmp/k && tar xJf .carry/gpu-k.tar.xz -C /tmp/k
tar xJf .carry/gpu-p.tar.xz
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee $OUT/device.txt
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
export LD_LIBRARY_PATH=$PWD/build-gpu/lib
src=$PWD; built_src=$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' build-gpu/CMakeCache.txt)
[ -e "$built_src" ] || { mkdir -p "$(dirname "$built_src")" && ln -s "$src" "$built_src"; }
P=build-gpu/bin K=/tmp/k/build-gpu/bin
{
  OMP_NUM_THREADS=8 timeout 100 $P/test_backends --gtest_brief=1 || echo "backends np1 FAILED"
  OMP_NUM_THREADS=4 timeout 100 mpirun -np 4 $P/test_backends --gtest_brief=1 || echo "backends np4 FAILED"
  OMP_NUM_THREADS=2 timeout 100 mpirun -np 4 $P/test_balance --gtest_brief=1 || echo "balance np4 FAILED"
} > $OUT/tests.log 2>&1
grep -E 'PASSED|FAILED|SKIPPED' $OUT/tests.log | sort | uniq -c
echo "t=$(el) tests done"
. bench/mps.sh
mps_start || exit 1
runs=$OUT/runs.jsonl
case_() {  # case_ LABEL BIN NP args...
  local label=$1 bin=$2 np=$3; shift 3
  rm -rf /tmp/drift-run
  if timeout 120 mpirun --bind-to none -np $np $bin/drift run "$@" --out /tmp/drift-run > /tmp/drift-run.log 2>&1; then
    printf '{"label":"%s","np":%d,"summary":%s}\n' "$label" $np "$(tr -d '\n' < /tmp/drift-run/summary.json)" >> $runs
    echo "$label: $(grep -o '"particle_steps_per_second": [0-9.e+]*' /tmp/drift-run/summary.json) $(grep -o '"exchanges_overlapped": [0-9]*' /tmp/drift-run/summary.json)"
  else echo "$label FAILED"; tail -5 /tmp/drift-run.log; fi
}
# Bitwise: overlap on and off on CUDA, 4 ranks, crossing and a balance every 50 steps.
for ov in on off; do
  case_ "same-$ov" $P 4 data/scenes/vortex.toml --backend cuda --set particles.count=1000000 --set time.steps=200 \
    --set balance.mode=every --set balance.every=50 --set migration.overlap=$ov --set output.final_csv=final.csv \
    --set output.progress_seconds=0 --set memory.defrag=interval --set memory.sort_interval=7
  cp /tmp/drift-run/final.csv /tmp/final-$ov.csv 2>/dev/null
done
cmp /tmp/final-on.csv /tmp/final-off.csv && echo "overlap on/off: final.csv identical" | tee $OUT/same.txt
U=(data/scenes/uniform.toml --backend cuda --set time.steps=1200 --set memory.defrag=auto --set output.progress_seconds=0)
for round in 1 2; do
  for np in 4 2; do
    [ $np = 2 ] && [ $(el) -gt 200 ] && continue
    case_ "ab-K-np$np-round$round" $K $np "${U[@]}" --set particles.count=$((4194304 * np)) --set time.dt=0.0025
    case_ "ab-P-np$np-round$round" $P $np "${U[@]}" --set particles.count=$((4194304 * np)) --set time.dt=0.0025
    case_ "ab-Poff-np$np-round$round" $P $np "${U[@]}" --set particles.count=$((4194304 * np)) --set time.dt=0.0025 --set migration.overlap=off
  done
done
echo "t=$(el) ab done"
for round in 1 2; do
  for per in 4194304 25000000; do
    for dt in 0.0025 1e-9; do
      case_ "share-P-$per-dt$dt-round$round" $P 4 "${U[@]}" --set particles.count=$((4 * per)) --set time.dt=$dt
    done
    case_ "share-K-$per-dt0.0025-round$round" $K 4 "${U[@]}" --set particles.count=$((4 * per)) --set time.dt=0.0025
    [ $(el) -gt 420 ] && break 2
  done
done
echo "t=$(el) share done"
BAL=(data/scenes/vortex.toml --backend cuda --set particles.count=100000000 --set particles.mean=[0.3,0.7]
     --set particles.sigma=0.08 --set time.steps=3 --set balance.mode=every --set migration.node_copy=on
     --set output.progress_seconds=0)
[ $(el) -lt 440 ] && DRIFT_TRACE=0.002 case_ "balance-1e8-P" $P 4 "${BAL[@]}" && grep 'drift trace' /tmp/drift-run.log > $OUT/balance-1e8-P.log && cp /tmp/drift-run/balance.csv $OUT/balance-1e8-P.csv
echo "t=$(el) all done"
mps_stop
cd $OUT && tar czf /tmp/all.tgz . && rm -rf ./* && mv /tmp/all.tgz ./all.tgz
