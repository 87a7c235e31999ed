#!/usr/bin/env bash
# One GPU call for this tree's open GPU checks, in order of need, within SECONDS_LEFT:
# the user-field door (tests at 1-3 ranks, then its cost), fields on a grid (tests, then
# bench/grid_gpu.sh), and the advance with its non-finite check against the build before it
# (bench/advance_ab.sh: BASE_DRIFT, a build from before it, against BIN_DIR/bin/drift). Each
# part gets what is left; the results go to OUT/results.tgz.
#   bench/session_gpu.sh BIN_DIR BASE_DRIFT OUT [SECONDS_LEFT]
set -uo pipefail
G=$1
BASE=$2
OUT=$3
LEFT=${4:-560}
start=$(date +%s)
left() { echo $((LEFT - ($(date +%s) - start))); }
mkdir -p "$OUT/r/ud" "$OUT/r/grid" "$OUT/r/ab"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUT/r/device.txt"
timeout $(( $(left) * 3 / 5 < 150 ? $(left) * 3 / 5 : 150 )) bash bench/user_door.sh "$G" "$OUT/r/ud" 1e8 20 1 > "$OUT/r/ud/summary.txt" 2>&1
timeout $(( $(left) * 3 / 4 )) bash bench/grid_gpu.sh "$G" "$OUT/r/grid" 1e8 20 > "$OUT/r/grid/summary.txt" 2>&1
timeout $(( $(left) - 5 )) bash bench/advance_ab.sh "$BASE" "$G/bin/drift" "$OUT/r/ab" 1e8 20 1 > "$OUT/r/ab/summary.txt" 2>&1
tar czf "$OUT/results.tgz" -C "$OUT/r" .
cat "$OUT/r/ud/summary.txt" "$OUT/r/grid/summary.txt" "$OUT/r/ab/summary.txt" | cut -c1-160
rm -rf "$OUT/r"
