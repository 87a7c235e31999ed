#!/usr/bin/env bash
# The 1 % crossing step of two builds of drift on the same GPU, under CUDA MPS, in turns
# (A B A B), so that a change to the exchange is measured against its parent in one call
# (STEPS=N for N steps a run instead of 400):
#   bench/ab_crossing.sh BUILD_A BUILD_B OUT_DIR
set -uo pipefail
A=$1/bin B=$2/bin OUT=$3
mkdir -p "$OUT"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
export LD_LIBRARY_PATH="$2/lib:$1/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
. "$(dirname "$0")/mps.sh"
nvidia-smi --query-gpu=name --format=csv,noheader > "$OUT/device.txt"
mps_start || exit 1
for round in 1 2; do
  for side in A B; do
    bin=$A; [ $side = B ] && bin=$B
    for np in 2 4; do
      rm -rf /tmp/drift-ab
      mpirun --bind-to none -np $np "$bin/drift" run data/scenes/uniform.toml --backend cuda --out /tmp/drift-ab \
        --set particles.count=$((4194304 * np)) --set time.dt=0.0025 --set time.steps=${STEPS:-400} --set memory.defrag=auto \
        --set output.progress_seconds=0 > /tmp/drift-ab.log 2>&1 || { echo "$side np$np FAILED"; tail -3 /tmp/drift-ab.log; continue; }
      printf '{"label":"ab-%s-round%d-np%d","np":%d,"summary":%s}\n' $side $round $np $np \
        "$(tr -d '\n' < /tmp/drift-ab/summary.json)" >> "$OUT/runs.jsonl"
      echo "$side round $round np $np: $(grep -o '"particle_steps_per_second": [0-9.e+]*' /tmp/drift-ab/summary.json)"
    done
  done
done
mps_stop
