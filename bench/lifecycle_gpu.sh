#!/usr/bin/env bash
# Particles that come and go on the GPU, in one call (docs/BENCHMARKS.md, docs/PARTICLES.md):
#  1. the step of a run without attributes against the build before carried columns
#     existed (drift bench step: RK4 vortex, 1e8 particles, both precisions), each build
#     in turn, twice;
#  2. the exchange with 0, 1 and 3 carried columns: the vortex scene with 1e7 particles on 4
#     ranks sharing the GPU, balancing on its threshold (summary.json's phases), and the
#     base build with none;
#  3. data/scenes/source.toml on the CUDA backend on 1 and 4 ranks: its final.csv and
#     balance.csv, to compare with the CPU's here.
# Everything lands in OUT_DIR/results.tgz (one file comes back).
#   bench/lifecycle_gpu.sh BASE_BIN NEW_BIN OUT_DIR
set -uo pipefail
BASE=$1
NEW=$2
OUT=$3
W=$(mktemp -d)
mkdir -p "$OUT" "$W/r"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$W/r/device.txt"
for rep in 1 2; do
  for which in base new; do
    bin=$BASE
    [ "$which" = new ] && bin=$NEW
    "$bin" bench step --particles 1e8 --precision float64,float32 --steps 20 --field vortex --dt 0.001 \
      --json "$W/r/step-$which-$rep.json" 2>&1 | tail -2 | sed "s/^/step $which #$rep: /"
  done
done
off=(--set viz.every=0 --set viz.movie=false --set output.pvtu_every=0 --set output.balance_chart=false
     --set particles.count=1e7 --set time.steps=200 --backend cuda)
run_x() {  # name, binary, extra args
  local name=$1 bin=$2
  shift 2
  OMP_NUM_THREADS=2 mpirun -np 4 "$bin" run data/scenes/vortex.toml --out "$W/x-$name" "${off[@]}" "$@" 2>&1 |
    grep -E "done|error" | sed "s/^/exchange $name: /"
  cp "$W/x-$name/summary.json" "$W/r/exchange-$name.json" 2>/dev/null
}
for rep in 1 2; do
  run_x "base-$rep" "$BASE"
  run_x "none-$rep" "$NEW"
  run_x "age-$rep" "$NEW" --set 'particles.attributes=["age"]'
  run_x "three-$rep" "$NEW" --set 'particles.attributes=["age","x0","y0"]'
done
for np in 1 4; do
  OMP_NUM_THREADS=2 mpirun -np $np "$NEW" run data/scenes/source.toml --backend cuda --out "$W/s$np" \
    --set viz.every=0 --set viz.movie=false --set output.balance_chart=false 2>&1 | grep -E "done|error" |
    sed "s/^/source np$np: /"
  for f in final.csv balance.csv summary.json; do cp "$W/s$np/$f" "$W/r/source-np$np-$f" 2>/dev/null; done
done
tar czf "$OUT/results.tgz" -C "$W/r" .
rm -rf "$W"
