#!/usr/bin/env bash
# Attributes and the non-finite look on the GPU, in one call (docs/BENCHMARKS.md):
#  1. the advance of three builds in turn (drift bench step, 1e8 particles, both precisions;
#     the vortex at dt 0.001, near stages, and the rotation): PRE, before the advance checked
#     positions; CHECK, the advance checking every position; NEW, positions looked at in a
#     pass of their own every 32 steps, and the distance attribute's hook in the advance;
#  2. the whole step, once, with 0, 2 and 8 carried attributes (none; x0, y0; age, x0, y0, distance
#     and four user attributes): the vortex on 1 rank (2e7 particles) and on 4 ranks sharing
#     the GPU (1e7, balancing on its threshold), summary.json of each;
#  0. (first) test_user_attributes compiled by nvcc (the update functor on the CUDA backend) on 1
#     and 3 ranks.
# Everything lands in OUT_DIR/results.tgz (one file comes back).
#   ROUNDS=2 bench/attributes_gpu.sh PRE_BIN CHECK_BIN NEW_BIN TEST_BIN OUT_DIR
# (ROUNDS: how often the builds' advance runs in turn; default 2)
set -uo pipefail
PRE=$1
CHECK=$2
NEW=$3
TEST=$4
OUT=$5
W=$(mktemp -d)
mkdir -p "$OUT" "$W/r"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$W/r/device.txt"
pack() { tar czf "$OUT/results.tgz" -C "$W/r" .; }
for np in 1 3; do
  timeout 120 mpirun -np $np "$TEST" 2>&1 | tail -3 | sed "s/^/test_user_attributes np$np: /" | tee -a "$W/r/tests.txt"
done
for rep in $(seq "${ROUNDS:-2}"); do
  for c in vortex:0.001 rotation:0.001; do
    f=${c%%:*} dt=${c#*:}
    for which in pre check new; do
      case $which in pre) bin=$PRE ;; check) bin=$CHECK ;; new) bin=$NEW ;; esac
      timeout 60 "$bin" bench step --particles 1e8 --precision float64,float32 --steps 20 --field "$f" --dt "$dt" \
        --json "$W/r/step-$which-$f-$rep.json" 2>&1 | tail -2 | sed "s/^/step $which $f #$rep: /"
    done
  done
  pack
done
user=""
for k in 1 2 3 4; do user="$user[[attribute]]\nname = \"a$k\"\n"; done
printf "$user" > "$W/user.toml"
off=(--set viz.every=0 --set viz.movie=false --set output.pvtu_every=0 --set output.balance_chart=false
     --set time.steps=200 --backend cuda)
run_a() {  # np, particles, name, extra args
  local np=$1 n=$2 name=$3
  shift 3
  cat data/scenes/vortex.toml > "$W/$name.toml"
  [ "${name%%-*}" = eight ] && { echo; cat "$W/user.toml"; } >> "$W/$name.toml"
  OMP_NUM_THREADS=2 timeout 120 mpirun -np "$np" "$NEW" run "$W/$name.toml" --out "$W/x-$np-$name" "${off[@]}" \
    --set particles.count="$n" "$@" 2>&1 | grep -E "done|error" | sed "s/^/np$np $name: /"
  cp "$W/x-$np-$name/summary.json" "$W/r/run-np$np-$name.json" 2>/dev/null
}
for rep in 1; do
  for np in 1 4; do
    n=2e7
    [ "$np" = 4 ] && n=1e7
    run_a "$np" "$n" "zero-$rep"
    run_a "$np" "$n" "two-$rep" --set 'particles.attributes=["x0","y0"]'
    run_a "$np" "$n" "eight-$rep" --set 'particles.attributes=["age","x0","y0","distance"]'
  done
  pack
done
pack
rm -rf "$W"
