#!/usr/bin/env bash
# One GPU call comparing builds on a grid series (docs/BENCHMARKS.md, "Fields on a grid"):
# `drift bench step` over 1000 steps, 1e8 particles in cell order, float64 and float32,
# for the steady 1024² grid, a two-frame series in memory and frames from disk every 10
# steps, each build in turn; then ncu on the series' advance of the first build; then a
# second round. The engine's grid tests (test_grid GridEngine.*, when carried) run at 1
# and 2 ranks first. Text results go straight to OUT (what a cut-off call has written
# still comes back), the runs' JSON to OUT/json.tgz.
#   bench/grid_series_ab.sh CARRY_DIR OUT BUILD [BUILD ...]
# CARRY_DIR holds the builds named (drift binaries, xz-compressed or plain) and may hold
# test_grid. Each line of OUT/long.txt: build, field, round, then particles, precision,
# whole step and advance (particle-steps/s), the rest of the step (ms), bytes a
# particle-step and the share of the copy roof.
set -uo pipefail
C=$1 OUT=$2
shift 2
W=${TMPDIR:-/tmp}/drift-pairs-bin R=$OUT/json
. "$(dirname "$0")/carried_bins.sh" "$C" "$W" "$R"
mv "$R/device.txt" "$OUT/device.txt"
if [ -x "$W/test_grid" ]; then
  for np in 1 2; do
    echo "== test_grid np$np"
    timeout 120 mpirun --bind-to none -np "$np" "$W/test_grid" --gtest_brief=1 --gtest_filter='GridEngine.*' || echo "test_grid np$np FAILED"
  done > "$OUT/tests.log" 2>&1
  grep -E "^==|PASSED|FAILED" "$OUT/tests.log" | sort | uniq -c
fi
rounds() {
  for f in grid grid-series grid-files; do
    for b in "$@"; do
      timeout 60 "$W/$b" bench step --particles 1e8 --precision float64,float32 --steps 1000 --order cells \
        --field "$f" --grid 1024 --json "$R/$b-$f-r$round.json" 2>&1 | tail -n +3 |
        sed "s/^/$b $f round $round: /" | tee -a "$OUT/long.txt" | cut -c1-140
    done
  done
  tar czf "$OUT/json.tgz" -C "$R" .
}
round=1 rounds "$@"
if command -v ncu >/dev/null; then
  timeout 90 ncu --kernel-name-base demangled -k regex:AdvanceKernel -c 1 --section SpeedOfLight --section Occupancy \
    --section WarpStateStats --section MemoryWorkloadAnalysis --section LaunchStats \
    --metrics lts__t_sector_hit_rate.pct,l1tex__t_sector_hit_rate.pct \
    "$W/$1" bench step --particles 1e8 --precision float64 --steps 2 --order cells --field grid-series --grid 1024 \
    > "$OUT/ncu-series.txt" 2>&1 || echo "ncu failed"
  grep -E "Duration|Registers Per|Achieved Occupancy|hit_rate|L1/TEX Hit|L2 Hit" "$OUT/ncu-series.txt" | cut -c1-140
fi
round=2 rounds "$@"
