#!/usr/bin/env bash
# D (the sort and gather launched after the next advance) against R (HEAD before it): CUDA tests
# of D; D overlap on/off bitwise; crossing and no crossing at 4 x 4.2M and 4 x 25M, a quarter of
# the SMs each and all SMs, two rounds R D R D.
set -u
T0=$(date +%s)
el() { echo $(( $(date +%s) - T0 )); }
mkdir -p /tmp/r && tar xJf .carry/gpu-r.tar.xz -C /tmp/r && tar xJf .carry/gpu-d.tar.xz
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee $OUT/device.txt
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
export LD_LIBRARY_PATH=$PWD/build-gpu/lib
src=$PWD; built_src=$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' build-gpu/CMakeCache.txt)
[ -e "$built_src" ] || { mkdir -p "$(dirname "$built_src")" && ln -s "$src" "$built_src"; }
D=build-gpu/bin R=/tmp/r/build-gpu/bin
{
  OMP_NUM_THREADS=8 timeout 100 $D/test_backends --gtest_brief=1 || echo "backends np1 FAILED"
  for np in 2 4; do OMP_NUM_THREADS=4 timeout 100 mpirun -np $np $D/test_backends --gtest_brief=1 || echo "backends np$np FAILED"; done
  for np in 2 3 4; do OMP_NUM_THREADS=2 timeout 120 mpirun -np $np $D/test_migration --gtest_brief=1 || echo "migration np$np FAILED"; done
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
for ov in on off; do
  case_ "same-$ov" $D 4 data/scenes/vortex.toml --backend cuda --set particles.count=1000000 --set time.steps=200 \
    --set balance.mode=every --set balance.every=50 --set migration.overlap=$ov --set output.final_csv=final.csv \
    --set output.progress_seconds=0 --set memory.defrag=interval --set memory.sort_interval=7
  cp /tmp/drift-run/final.csv /tmp/final-$ov.csv 2>/dev/null
done
cmp /tmp/final-on.csv /tmp/final-off.csv && echo "overlap on/off: final.csv identical" | tee $OUT/same.txt
U=(data/scenes/uniform.toml --backend cuda --set time.steps=1200 --set memory.defrag=auto --set output.progress_seconds=0)
for sm in 25 100; do
  [ $sm = 100 ] && { mps_stop; sleep 1; unset CUDA_MPS_ACTIVE_THREAD_PERCENTAGE; mps_start || exit 1; }
  [ $sm = 25 ] && { mps_stop; sleep 1; export CUDA_MPS_ACTIVE_THREAD_PERCENTAGE=25; mps_start || exit 1; }
  for round in 1 2; do
    for per in 4194304 25000000; do
      N=$((4 * per))
      case_ "sm$sm-$per-R-round$round" $R 4 "${U[@]}" --set particles.count=$N --set time.dt=0.0025
      case_ "sm$sm-$per-D-round$round" $D 4 "${U[@]}" --set particles.count=$N --set time.dt=0.0025
      case_ "sm$sm-$per-Doff-round$round" $D 4 "${U[@]}" --set particles.count=$N --set time.dt=0.0025 --set migration.overlap=off
      case_ "sm$sm-$per-D-nocross-round$round" $D 4 "${U[@]}" --set particles.count=$N --set time.dt=1e-9
      [ $(el) -gt 470 ] && break 3
    done
  done
done
echo "t=$(el) crossing done"
mps_stop
cd $OUT && tar czf /tmp/all.tgz . && rm -rf ./* && mv /tmp/all.tgz ./all.tgz
