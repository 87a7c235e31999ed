#!/usr/bin/env bash
# The user-field door against the built-in one, in one call (docs/BENCHMARKS.md, "A field
# of your own"): the user-field tests on the backend at hand at 1-3 ranks, then
# `drift bench step` for rotation and vortex, each built-in and as a user field with the
# same arithmetic, in turns, twice: the rotation at dt 0.001, the vortex at dt 0.02 (above
# 1/64, where the built-in vortex also takes plain slices), and the built-in vortex at dt
# 0.001 with its near stages for reference.
#   bench/user_door.sh BUILD_DIR OUT_DIR [PARTICLES] [STEPS] [ROUNDS]
set -uo pipefail
B=${1:-build-gpu}/bin
OUT=${2:-/tmp/drift-user-door}
N=${3:-1e8}
S=${4:-20}
R=${5:-2}
mkdir -p "$OUT"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
{ nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader 2>/dev/null || grep -m1 'model name' /proc/cpuinfo; nproc; } | tee "$OUT/device.txt"
{
  for np in 1 2 3; do
    echo "== test_user_field np$np"
    mpirun --bind-to none -np "$np" "$B/test_user_field" --gtest_brief=1 || echo "user_field np$np FAILED"
  done
  echo "== test_backends np1"
  "$B/test_backends" --gtest_brief=1 || echo "backends FAILED"
} > "$OUT/tests.log" 2>&1
grep -E 'PASSED|FAILED|Skipped|SKIPPED' "$OUT/tests.log"
for rep in $(seq "$R"); do
  for c in rotation:0.001 user-rotation:0.001 vortex:0.02 user-vortex:0.02 vortex:0.001; do
    f=${c%%:*} dt=${c#*:}
    "$B/drift" bench step --particles "$N" --precision float64,float32 --steps "$S" --field "$f" --dt "$dt" \
      --json "$OUT/step-$f-$dt-$rep.json" 2>&1 | tail -2 | sed "s/^/$f dt $dt #$rep: /"
  done
done
