#!/usr/bin/env bash
# One GPU call that checks a build against the builds before it (docs/BENCHMARKS.md): the
# CUDA tests of the user-field door and of fields on a grid at 1-3 ranks, the grid cases
# against OLD (bench/grid_ab.sh, and frames from disk over 100 steps), and the advance
# against BASE (bench/advance_ab.sh). The results go to OUT/results.tgz.
#   bench/session_gpu2.sh BIN_DIR OLD_DRIFT BASE_DRIFT OUT
set -uo pipefail
G=$1 OLD=$2 BASE=$3 OUT=$4
R=$OUT/r
mkdir -p "$R/ab" "$R/grid-ab"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$R/device.txt"
{
  for t in test_grid test_user_field; do
    for np in 1 2 3; do
      echo "== $t np$np"
      mpirun --bind-to none -np "$np" "$G/bin/$t" --gtest_brief=1 || echo "$t np$np FAILED"
    done
  done
  echo "== test_backends np1"
  "$G/bin/test_backends" --gtest_brief=1 || echo "test_backends FAILED"
} > "$R/tests.log" 2>&1
grep -E "^==|PASSED|FAILED" "$R/tests.log"
bash bench/grid_ab.sh "$OLD" "$G/bin/drift" "$R/grid-ab" 1e8 20 1 > "$R/grid-ab/summary.txt" 2>&1
for w in old new; do
  b=$OLD
  [ "$w" = new ] && b=$G/bin/drift
  for f in grid-files grid-series; do
    "$b" bench step --particles 1e8 --precision float64,float32 --steps 100 --order cells --field "$f" --grid 1024 \
      --json "$R/grid-ab/$w-$f-100.json" 2>&1 | tail -n +3 | sed "s/^/$w $f 100 steps: /"
  done
done >> "$R/grid-ab/summary.txt" 2>&1
bash bench/advance_ab.sh "$BASE" "$G/bin/drift" "$R/ab" 1e8 20 2 > "$R/ab/summary.txt" 2>&1
cat "$R/grid-ab/summary.txt" "$R/ab/summary.txt" | cut -c1-140
tar czf "$OUT/results.tgz" -C "$R" .
rm -rf "$R"
