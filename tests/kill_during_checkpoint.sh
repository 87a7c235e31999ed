#!/usr/bin/env bash
# The whole job is killed with SIGKILL while it writes a checkpoint; a restart (on
# another number of ranks) from the checkpoint directory resumes from the last
# complete checkpoint and ends in exactly the state of an uninterrupted run.
#   kill_during_checkpoint.sh DRIFT MPIEXEC SCENE
set -euo pipefail
drift=$1 mpiexec=$2 scene=$3
work=$(mktemp -d)
trap 'pkill -9 -f -- "--out $work/" 2>/dev/null || true; rm -rf "$work"' EXIT
source "$(dirname "$0")/plain_vortex.sh"
common=("${plain_vortex[@]}"
        --set particles.count=200000 --set time.steps=150 --set checkpoint.keep=2
        --set output.progress_seconds=0 --set output.final_csv=final.csv)

"$mpiexec" -np 2 "$drift" run "$scene" --out "$work/ref" "${common[@]}" > "$work/ref.log" 2>&1

caught=0
for attempt in 1 2 3 4 5; do
  rm -rf "$work/run"
  setsid "$mpiexec" -np 2 "$drift" run "$scene" --out "$work/run" "${common[@]}" --set checkpoint.every=1 \
    > "$work/run.log" 2>&1 &
  job=$!
  # Wait until one checkpoint is complete and the next one is being written, then kill
  # every process of the job at once.
  while kill -0 "$job" 2>/dev/null; do
    if compgen -G "$work/run/checkpoints/checkpoint_*.h5" > /dev/null &&
       compgen -G "$work/run/checkpoints/checkpoint_*.h5.tmp" > /dev/null; then
      kill -9 -- "-$job" 2>/dev/null || true
      pkill -9 -f -- "--out $work/run" 2>/dev/null || true
      break
    fi
    sleep 0.002
  done
  wait "$job" 2>/dev/null || true
  if compgen -G "$work/run/checkpoints/checkpoint_*.h5.tmp" > /dev/null; then
    caught=1
    break
  fi
  echo "attempt $attempt: the job ended before a write in progress was caught; again"
done
[ "$caught" = 1 ] || { echo "FAIL: never killed the job in the middle of a checkpoint write"; exit 1; }
echo "killed during the write of $(basename "$(compgen -G "$work/run/checkpoints/checkpoint_*.h5.tmp" | head -1)")"
ls "$work/run/checkpoints"

"$mpiexec" -np 3 "$drift" run "$scene" --out "$work/run" --restart "$work/run/checkpoints" "${common[@]}" \
  --set checkpoint.every=1 > "$work/restart.log" 2>&1 || { cat "$work/restart.log"; exit 1; }
grep "restarting from" "$work/restart.log"
if ! cmp "$work/ref/final.csv" "$work/run/final.csv"; then
  echo "FAIL: the restarted run does not end in the state of the uninterrupted one"
  exit 1
fi
echo "PASS: resumed from the last complete checkpoint; final state identical to the uninterrupted run"
