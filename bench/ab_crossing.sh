#!/usr/bin/env bash
# The 1 % crossing step of two builds of drift on the same GPU, under CUDA MPS, in turns
# (A B A B), so that a change to the exchange is measured against its parent in one call:
#   bench/ab_crossing.sh BUILD_A BUILD_B OUT_DIR
# Settings (environment): STEPS (steps a run, 400), NPS (rank counts, "2 4"), PER (particles
# a rank, "4194304"), SMS (MPS active thread percentages, "100"), DTS (time steps, "0.0025":
# about 1 % crossing; 1e-9: none), ROUNDS (2). With SAME=1 it first checks that both builds
# write the same final.csv bytes (the vortex on 2 ranks, time-sliced, 200 steps, a balance
# every 50); with KERNELS=1 it ends
# with ncu's time of every kernel of 30 launches on rank 0 of 2 ranks (time-sliced: each
# kernel alone on the GPU), per build, size and dt.
set -uo pipefail
A=$1/bin B=$2/bin OUT=$3
mkdir -p "$OUT"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
export LD_LIBRARY_PATH="$2/lib:$1/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
. "$(dirname "$0")/mps.sh"
. "$(dirname "$0")/ncu.sh"
nvidia-smi --query-gpu=name --format=csv,noheader > "$OUT/device.txt"
U=data/scenes/uniform.toml
common=(--backend cuda --set memory.defrag=auto --set output.progress_seconds=0)
side_bin() { if [ "$1" = A ]; then echo "$A"; else echo "$B"; fi; }

if [ "${SAME:-0}" = 1 ]; then
  for side in A B; do
    rm -rf "/tmp/drift-same-$side"
    mpirun --bind-to none -np 2 "$(side_bin $side)/drift" run data/scenes/vortex.toml "${common[@]}" \
      --set particles.count=200000 --set time.steps=200 --set balance.mode=every --set balance.every=50 \
      --set output.final_csv=final.csv \
      --out "/tmp/drift-same-$side" > "/tmp/drift-same-$side.log" 2>&1 || { echo "same $side FAILED"; tail -3 "/tmp/drift-same-$side.log"; }
  done
  if cmp -s /tmp/drift-same-A/final.csv /tmp/drift-same-B/final.csv; then echo "final.csv: same bytes" | tee "$OUT/same.txt"
  else echo "final.csv: DIFFERENT" | tee "$OUT/same.txt"; fi
fi

if [ "${ROUNDS:-2}" -gt 0 ]; then
mps_start || exit 1
for round in $(seq 1 "${ROUNDS:-2}"); do
  for per in ${PER:-4194304}; do
    for dt in ${DTS:-0.0025}; do
      for sm in ${SMS:-100}; do
        for side in A B; do
          for np in ${NPS:-2 4}; do
            rm -rf /tmp/drift-ab
            label="ab-$side-round$round-np$np-$per-dt$dt-sm$sm"
            CUDA_MPS_ACTIVE_THREAD_PERCENTAGE=$sm mpirun --bind-to none -np "$np" "$(side_bin $side)/drift" run $U \
              "${common[@]}" --out /tmp/drift-ab --set particles.count=$((per * np)) --set time.dt="$dt" \
              --set time.steps="${STEPS:-400}" > /tmp/drift-ab.log 2>&1 || { echo "$label FAILED"; tail -3 /tmp/drift-ab.log; continue; }
            printf '{"label":"%s","np":%d,"summary":%s}\n' "$label" "$np" "$(tr -d '\n' < /tmp/drift-ab/summary.json)" >> "$OUT/runs.jsonl"
            echo "$label: $(grep -o '"particle_steps_per_second": [0-9.e+]*' /tmp/drift-ab/summary.json)"
          done
        done
      done
    done
  done
done
mps_stop
fi

if [ "${KERNELS:-0}" = 1 ]; then
  for per in ${PER:-4194304}; do
    for dt in ${DTS:-0.0025}; do
      skip=400; [ "$dt" = 1e-9 ] && skip=60  # past the start; a step without crossing has one kernel
      for side in A B; do
        ncu_rank0 "$OUT/kernels-$side-$per-dt$dt.csv" $skip "$(side_bin $side)/drift" run $U "${common[@]}" \
          --set time.steps=150 --set particles.count=$((2 * per)) --set time.dt="$dt"
      done
    done
  done
fi
