#!/usr/bin/env bash
# Soak: TRIALS runs (DRIFT_SOAK_TRIALS, default 5) that are killed with SIGKILL at a random
# moment, restarted from their checkpoint directory on another rank count, killed again
# while time is left, and finished; each must end with the final state of an
# uninterrupted run. Reports trials, kills, restarts and mismatches; fails on any mismatch.
#   soak_restart.sh DRIFT MPIEXEC SCENE
set -uo pipefail
drift=$1 mpiexec=$2 scene=$3
trials=${DRIFT_SOAK_TRIALS:-5}
work=$(mktemp -d)
trap 'pkill -9 -f -- "--out $work/" 2>/dev/null || true; rm -rf "$work"' EXIT
source "$(dirname "$0")/plain_vortex.sh"
common=("${plain_vortex[@]}"
        --set particles.count=40000 --set time.steps=120 --set checkpoint.keep=2 --set checkpoint.every=3
        --set output.progress_seconds=0 --set output.final_csv=final.csv)
"$mpiexec" -np 2 "$drift" run "$scene" --out "$work/ref" "${common[@]}" > "$work/ref.log" 2>&1 || {
  cat "$work/ref.log"
  exit 1
}
RANDOM=${DRIFT_SOAK_SEED:-2013}
kills=0 restarts=0 mismatches=0
for trial in $(seq "$trials"); do
  out="$work/t$trial"
  restart=()
  for round in 1 2 3 4; do
    np=$((2 + (trial + round) % 2))
    setsid "$mpiexec" -np "$np" "$drift" run "$scene" --out "$out" "${common[@]}" "${restart[@]}" \
      > "$out.$round.log" 2>&1 &
    job=$!
    # Kill in rounds 1-3 after a random 0.1-1.0 s, unless the run ends first; round 4 runs out.
    if [ "$round" -lt 4 ]; then
      sleep "0.$((RANDOM % 9 + 1))"
      if kill -0 "$job" 2>/dev/null; then
        kill -9 -- "-$job" 2>/dev/null || true
        pkill -9 -f -- "--out $out" 2>/dev/null || true
        kills=$((kills + 1))
      fi
    fi
    wait "$job" 2>/dev/null
    code=$?
    [ -f "$out/final.csv" ] && [ "$code" -eq 0 ] && break
    # Killed before a first checkpoint: start over; else continue from the directory.
    if compgen -G "$out/checkpoints/checkpoint_*.h5" > /dev/null; then
      restart=(--restart "$out/checkpoints")
      restarts=$((restarts + 1))
    else
      rm -rf "$out"
      restart=()
    fi
  done
  if ! cmp -s "$work/ref/final.csv" "$out/final.csv"; then
    mismatches=$((mismatches + 1))
    echo "trial $trial: final.csv differs from the uninterrupted run's"
    tail -3 "$out".*.log
  fi
done
echo "soak: $trials trials, $kills kills, $restarts restarts, $mismatches mismatches"
[ "$restarts" -gt 0 ] || { echo "FAIL: no run was restarted from a checkpoint (every kill came before the first)"; exit 1; }
[ "$mismatches" -eq 0 ]
