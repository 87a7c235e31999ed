#!/usr/bin/env bash
# Two builds of drift against each other on fields on a grid, in one call
# (docs/BENCHMARKS.md, "Fields on a grid"): `drift bench step` for the analytic vortex and
# the grid cases of bench/grid_gpu.sh, cell order, both precisions, each build in turn,
# ROUNDS times.
#   bench/grid_ab.sh BASE_BIN NEW_BIN OUT_DIR [PARTICLES] [STEPS] [ROUNDS]
set -uo pipefail
BASE=$1
NEW=$2
OUT=${3:-/tmp/drift-grid-ab}
N=${4:-1e8}
S=${5:-20}
R=${6:-2}
mkdir -p "$OUT"
for rep in $(seq "$R"); do
  for c in "vortex:--field vortex" "grid1024:--field grid --grid 1024" "grid4096:--field grid --grid 4096" \
           "series1024:--field grid-series --grid 1024" "files1024:--field grid-files --grid 1024" \
           "cubic1024:--field grid --grid 1024 --interpolation cubic"; do
    name=${c%%:*} args=${c#*:}
    for which in base new; do
      bin=$BASE
      [ "$which" = new ] && bin=$NEW
      # shellcheck disable=SC2086
      "$bin" bench step --particles "$N" --precision float64,float32 --steps "$S" --order cells $args \
        --json "$OUT/$which-$name-$rep.json" 2>&1 | tail -n +3 | sed "s/^/$which $name #$rep: /"
    done
  done
done
