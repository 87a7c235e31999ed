#!/usr/bin/env bash
# Two builds of drift against each other in one call (docs/BENCHMARKS.md): `drift bench
# step` for the vortex (dt 0.001: near stages; and 0.02: plain slices) and the rotation, both
# precisions, each build in turn, ROUNDS times, so that a change to the advance is measured
# against the code before it on the same GPU.
#   bench/advance_ab.sh BASE_BIN NEW_BIN OUT_DIR [PARTICLES] [STEPS] [ROUNDS]
set -uo pipefail
BASE=$1
NEW=$2
OUT=${3:-/tmp/drift-ab}
N=${4:-1e8}
S=${5:-20}
R=${6:-2}
mkdir -p "$OUT"
for rep in $(seq "$R"); do
  for c in vortex:0.001 vortex:0.02 rotation:0.001; do
    f=${c%%:*} dt=${c#*:}
    for which in base new; do
      bin=$BASE
      [ "$which" = new ] && bin=$NEW
      "$bin" bench step --particles "$N" --precision float64,float32 --steps "$S" --field "$f" --dt "$dt" \
        --json "$OUT/$which-$f-$dt-$rep.json" 2>&1 | tail -2 | sed "s/^/$which $f dt $dt #$rep: /"
    done
  done
done
