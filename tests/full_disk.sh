#!/usr/bin/env bash
# A full disk while checkpoints and snapshots are written: TRIALS 2-rank runs
# (DRIFT_FULL_DISK_TRIALS, default 12) of 10,000 particles and 600 steps with a checkpoint every
# step and an H5Part snapshot every 40, into a 16 MiB tmpfs that another process fills 512 KiB at a time from
# a random moment on. Every run must end on its own within LIMIT seconds (no hang) with
# exit code 0, or 3 and a message that names the full disk; then, with the filler's file
# gone, a restart from the checkpoint directory must end in the uninterrupted run's state.
# Needs a tmpfs mount (root); where none can be mounted it exits 77 (ctest: skipped).
#   full_disk.sh DRIFT MPIEXEC SCENE
set -uo pipefail
drift=$1 mpiexec=$2 scene=$3
trials=${DRIFT_FULL_DISK_TRIALS:-12}
limit=${DRIFT_FULL_DISK_LIMIT:-60}
work=$(mktemp -d)
mnt=$work/disk
mkdir -p "$mnt"
cleanup() {
  pkill -9 -f -- "--out $mnt/" 2>/dev/null || true
  [ -n "${filler:-}" ] && kill -9 "$filler" 2>/dev/null
  umount "$mnt" 2>/dev/null
  rm -rf "$work"
}
trap cleanup EXIT
if ! mount -t tmpfs -o size=16m drift-full-disk "$mnt" 2>"$work/mount.err"; then
  echo "full_disk: skipped: cannot mount a tmpfs here ($(head -c 200 "$work/mount.err"))"
  exit 77
fi
source "$(dirname "$0")/plain_vortex.sh"
common=("${plain_vortex[@]}"
        --set particles.count=10000 --set time.steps=600 --set checkpoint.keep=2 --set checkpoint.every=1
        --set output.progress_seconds=0 --set output.final_csv=final.csv)
"$mpiexec" -np 2 "$drift" run "$scene" --out "$work/ref" "${common[@]}" > "$work/ref.log" 2>&1 || {
  cat "$work/ref.log"
  exit 1
}
RANDOM=${DRIFT_FULL_DISK_SEED:-2013}
full=0 finished=0 failures=0
for trial in $(seq "$trials"); do
  rm -rf "${mnt:?}"/*
  out=$mnt/t$trial
  log=$work/t$trial.log
  # H5Part snapshots every 40 steps too, so that the disk may fill during either kind of write.
  timeout -s KILL "$limit" "$mpiexec" -np 2 "$drift" run "$scene" --out "$out" "${common[@]}" \
    --set output.h5_every=40 > "$log" 2>&1 &
  job=$!
  # The filler starts after 0.1-0.9 s and adds 512 KiB every 10 ms until the disk is full.
  (
    sleep "0.$((RANDOM % 9 + 1))"
    for _ in $(seq 200); do
      dd if=/dev/zero bs=512k count=1 2>/dev/null >> "$mnt/fill" || break
      sleep 0.01
    done
  ) &
  filler=$!
  wait "$job"
  code=$?
  kill -9 "$filler" 2>/dev/null
  wait "$filler" 2>/dev/null
  filler=
  if [ "$code" -eq 137 ]; then
    failures=$((failures + 1))
    echo "trial $trial: FAIL: still running after $limit s (a hang); killed"
    pkill -9 -f -- "--out $out" 2>/dev/null || true
    tail -3 "$log"
    continue
  fi
  if [ "$code" -eq 0 ]; then
    finished=$((finished + 1))
  elif [ "$code" -eq 3 ] && grep -q "No space left on device" "$log"; then
    full=$((full + 1))
  else
    failures=$((failures + 1))
    echo "trial $trial: FAIL: exit code $code, expected 0 or 3 with 'No space left on device'"
    tail -5 "$log"
    continue
  fi
  # With room again, the newest complete checkpoint ends in the uninterrupted run's state.
  rm -f "$mnt/fill"
  if [ "$code" -eq 3 ]; then
    if ! compgen -G "$out/checkpoints/checkpoint_*.h5" > /dev/null; then
      echo "trial $trial: the disk filled before the first checkpoint: nothing to restart"
      continue
    fi
    if compgen -G "$out/checkpoints/*.tmp" > /dev/null; then
      failures=$((failures + 1))
      echo "trial $trial: FAIL: a partial checkpoint was left behind: $(ls "$out/checkpoints")"
    fi
    if ! timeout -s KILL "$limit" "$mpiexec" -np 2 "$drift" run "$scene" --out "$out" "${common[@]}" \
      --restart "$out/checkpoints" > "$log.restart" 2>&1; then
      failures=$((failures + 1))
      echo "trial $trial: FAIL: the restart failed"
      tail -5 "$log.restart"
      continue
    fi
  fi
  if ! cmp -s "$work/ref/final.csv" "$out/final.csv"; then
    failures=$((failures + 1))
    echo "trial $trial: FAIL: final.csv differs from the uninterrupted run's"
  fi
done
echo "full_disk: $trials trials: $full stopped on a full disk (exit 3), $finished finished, $failures failures"
[ "$full" -gt 0 ] || { echo "FAIL: the disk never filled during a run"; exit 1; }
[ "$failures" -eq 0 ]
