#!/usr/bin/env bash
# The crossing step for a rank that has the GPU nearly to itself, on one GPU:
#   bench/strip_crossing.sh OUT_DIR BUILD [BUILD...]
# The uniform field (u = 1, v = 0) in the periodic unit box. "alone": one rank, nothing
# crosses (the advance-only rate). "strip": two ranks under CUDA MPS, the first grid cut at
# x = 1 - STRIP (decomposition.x_cuts) and dt = STRIP, so that every step rank 0 (a share
# 1 - STRIP of the particles) sends the STRIP / (1 - STRIP) of its particles nearest its
# right edge to rank 1 and gets all of rank 1's back across the periodic edge: rank 1's
# kernels are a hundredth of rank 0's. The ratio strip / alone is the full step's rate at
# that crossing over the advance-only rate. Several builds run in turns, each labelled with
# its folder's name, and the strip with each memory.order in ORDERS ("slots"). Settings
# (environment): PER (particles in all, "4194304 25000000 100000000"), STEPS (400),
# ROUNDS (2), STRIP (0.01), ORDERS, SPLIT (unset: both ranks may use every SM; a
# percentage: MPS holds rank 0, and the rank alone, to SPLIT % of the SMs and rank 1 to
# the rest, so that rank 1's kernels need not wait for rank 0's advance to drain). With KERNELS=1 it
# ends with ncu's full sections of rank 0's kernels in the strip (time-sliced, without
# MPS) at the sizes in KPER ("25000000"): the advance, the arrivals' kernel, the sort and
# the gather, two launches each past the start, per build.
set -uo pipefail
OUT=$1
shift
mkdir -p "$OUT"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
for b in "$@"; do [ -d "$b/lib" ] && export LD_LIBRARY_PATH="$b/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"; done
. "$(dirname "$0")/mps.sh"
nvidia-smi --query-gpu=name --format=csv,noheader > "$OUT/device.txt"
STRIP=${STRIP:-0.01}
cut=$(python3 -c "print(1 - $STRIP)")
U=(data/scenes/uniform.toml --backend cuda --set field.v=0 --set time.dt="$STRIP" --set output.progress_seconds=0
   --set memory.defrag=auto)
run() {  # build label np extra...
  local bin=$1/bin label=$(basename "$1")${SPLIT:+-split$SPLIT}-$2 np=$3
  shift 3
  rm -rf /tmp/drift-strip
  local wrap=()
  [ -n "${SPLIT:-}" ] && wrap=(sh -c 'p=$0; [ "$OMPI_COMM_WORLD_RANK" = 0 ] || p=$((100 - p))
    CUDA_MPS_ACTIVE_THREAD_PERCENTAGE=$p exec "$@"' "$SPLIT")
  mpirun --bind-to none -np "$np" "${wrap[@]}" "$bin/drift" run "${U[@]}" --out /tmp/drift-strip "$@" > /tmp/drift-strip.log 2>&1 ||
    { echo "$label FAILED"; tail -3 /tmp/drift-strip.log; return; }
  printf '{"label":"%s","np":%d,"summary":%s}\n' "$label" "$np" "$(tr -d '\n' < /tmp/drift-strip/summary.json)" >> "$OUT/runs.jsonl"
  echo "$label: $(grep -o '"particle_steps_per_second": [0-9.e+]*' /tmp/drift-strip/summary.json)"
}
if [ "${ROUNDS:-2}" -gt 0 ]; then
  mps_start || exit 1
  for round in $(seq 1 "${ROUNDS:-2}"); do
    for n in ${PER:-4194304 25000000 100000000}; do
      for b in "$@"; do
        run "$b" "alone-round$round-$n" 1 --set particles.count="$n" --set time.steps="${STEPS:-400}"
        for o in ${ORDERS:-slots}; do
          run "$b" "$o-strip-round$round-$n" 2 --set particles.count="$n" --set time.steps="${STEPS:-400}" \
            --set "decomposition.x_cuts=[$cut]" --set memory.order="$o"
        done
      done
    done
  done
  mps_stop
fi
if [ "${KERNELS:-0}" = 1 ]; then
  . "$(dirname "$0")/ncu.sh"
  for n in ${KPER:-25000000}; do for b in "$@"; do for o in ${ORDERS:-slots}; do
    NCU_OPTS="--kernel-name-base demangled -k regex:UnpackThenAdvance|ArriveThenAdvance|SlotIsIndex|Onesweep|PackSorted --launch-count 10 --set full" \
      ncu_rank0 "$OUT/ncu-$(basename "$b")-$o-$n.txt" 200 "$b/bin/drift" run "${U[@]}" --set particles.count="$n" \
      --set time.steps=120 --set "decomposition.x_cuts=[$cut]" --set memory.order="$o"
  done; done; done
fi
