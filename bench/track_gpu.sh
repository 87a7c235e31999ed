#!/usr/bin/env bash
# The distance hook compiled in or out of the device's advance, in one call
# (docs/BENCHMARKS.md, "The non-finite look and carried attributes on the GPU"):
#  0. test_user_attributes compiled by nvcc on 1 and 3 ranks (NEW's);
#  1. the advance of three builds in turn (drift bench step, 1e8 particles, both precisions;
#     the vortex at dt 0.001, near stages, and the rotation): PRE, before the advance checked
#     positions; HOOK, the distance's hook a runtime branch in every launch; NEW, a launch
#     compiled with or without the distance (Track, advance_kernel.hpp);
#     ALT, when given, is another build of NEW's code (a variant under test), timed alike;
#  2. the whole step of HOOK and NEW with and without the distance attribute (drift run, the
#     vortex, 1 rank, 2e7 particles, 200 steps), summary.json of each.
# Everything lands in OUT_DIR/results.tgz (one file comes back).
#   ROUNDS=3 bench/track_gpu.sh PRE_BIN HOOK_BIN NEW_BIN TEST_BIN OUT_DIR [ALT_BIN]
set -uo pipefail
PRE=$1
HOOK=$2
NEW=$3
TEST=$4
OUT=$5
ALT=${6:-}
W=$(mktemp -d)
mkdir -p "$OUT" "$W/r"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$W/r/device.txt"
pack() { tar czf "$OUT/results.tgz" -C "$W/r" .; }
for np in 1 3; do
  timeout 120 mpirun -np $np "$TEST" 2>&1 | tail -3 | sed "s/^/test_user_attributes np$np: /" | tee -a "$W/r/tests.txt"
done
pack
for rep in $(seq "${ROUNDS:-3}"); do
  for f in vortex rotation; do
    for which in pre hook new ${ALT:+alt}; do
      case $which in pre) bin=$PRE ;; hook) bin=$HOOK ;; new) bin=$NEW ;; alt) bin=$ALT ;; esac
      timeout 60 "$bin" bench step --particles 1e8 --precision float64,float32 --steps 20 --field "$f" --dt 0.001 \
        --json "$W/r/step-$which-$f-$rep.json" 2>&1 | tail -2 | sed "s/^/step $which $f #$rep: /"
    done
  done
  pack
done
off=(--set viz.every=0 --set viz.movie=false --set output.pvtu_every=0 --set output.balance_chart=false
     --set time.steps=200 --backend cuda --set particles.count=2e7)
for rep in 1 2; do
  for which in hook new; do
    case $which in hook) bin=$HOOK ;; new) bin=$NEW ;; esac
    for attrs in none distance; do
      set_attrs=()
      [ "$attrs" = distance ] && set_attrs=(--set 'particles.attributes=["distance"]')
      timeout 90 "$bin" run data/scenes/vortex.toml --out "$W/x-$which-$attrs-$rep" "${off[@]}" "${set_attrs[@]}" 2>&1 |
        grep -E "done|error" | sed "s/^/run $which $attrs #$rep: /"
      cp "$W/x-$which-$attrs-$rep/summary.json" "$W/r/run-$which-$attrs-$rep.json" 2>/dev/null
      rm -rf "$W/x-$which-$attrs-$rep"
    done
  done
  pack
done
pack
rm -rf "$W"
