#!/usr/bin/env bash
# Gridded fields on the GPU in one call (docs/BENCHMARKS.md, "Fields on a grid"): the grid
# tests on the CUDA backend at 1-3 ranks, then `drift bench step` for the analytic vortex
# beside the vortex on a grid (1024^2 steady, two frames in memory, frames on disk every 10
# steps; 4096^2 steady; bicubic), particles in slot order and in cell order, both
# precisions; then the L2 hit rate of the advance (ncu) for the vortex and the two grids.
#   bench/grid_gpu.sh BUILD_DIR OUT_DIR [PARTICLES] [STEPS]
set -uo pipefail
B=${1:-build-gpu}/bin
OUT=${2:-/tmp/drift-grid}
N=${3:-1e8}
S=${4:-20}
mkdir -p "$OUT"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
{ nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader 2>/dev/null || grep -m1 'model name' /proc/cpuinfo; nproc; } > "$OUT/device.txt"
{
  for np in 3; do
    echo "== test_grid np$np"
    mpirun --bind-to none -np "$np" "$B/test_grid" --gtest_brief=1 || echo "grid np$np FAILED"
  done
} > "$OUT/grid-tests.log" 2>&1
grep -E 'PASSED|FAILED' "$OUT/grid-tests.log"
run() {  # name, then bench step arguments
  local name=$1
  shift
  "$B/drift" bench step --particles "$N" --precision float64,float32 --steps "$S" --json "$OUT/step-$name.json" "$@" \
    2>&1 | tail -n +3 | sed "s/^/$name: /"
}
run vortex-cells --field vortex --order cells
run grid1024-cells --field grid --grid 1024 --order cells
run grid1024-slots --field grid --grid 1024 --order slots
run grid1024-files-cells --field grid-files --grid 1024 --order cells
run grid4096-cells --field grid --grid 4096 --order cells
run grid1024-series-cells --field grid-series --grid 1024 --order cells
run grid1024-cubic-cells --field grid --grid 1024 --order cells --interpolation cubic
run vortex-slots --field vortex --order slots
# L2 hit rate and DRAM traffic of the advance (the select kernel that runs AdvanceKernel).
if command -v ncu >/dev/null; then
  for c in "grid1024:--field grid --grid 1024" "grid4096:--field grid --grid 4096" "vortex:--field vortex"; do
    name=${c%%:*} args=${c#*:}
    # shellcheck disable=SC2086
    ncu --kernel-name-base demangled -k regex:AdvanceKernel -c 1 \
      --metrics lts__t_sector_hit_rate.pct,dram__bytes_read.sum,gpu__time_duration.sum \
      "$B/drift" bench step --particles "$N" --precision float64 --steps 2 --order cells $args \
      > "$OUT/ncu-$name.txt" 2>&1 || echo "ncu $name failed"
    grep -E "lts__t_sector_hit_rate|dram__bytes_read|gpu__time_duration" "$OUT/ncu-$name.txt" | tail -3 | sed "s/^/ncu $name: /"
  done
fi
