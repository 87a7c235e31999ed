#!/usr/bin/env bash
# One GPU call: the series' advance against the steady grid's by grid size, to see where
# the three frames a step's stages read stop fitting in L2 (docs/BENCHMARKS.md, "Fields on
# a grid"). `drift bench step` over 300 steps, 1e8 particles in cell order, float64 and
# float32, steady grid and two frames in memory, N² nodes for each N given; then ncu's L2
# sectors of both advances at 1024². Text to OUT/sizes.txt, the runs' JSON to OUT/json.tgz.
#   bench/grid_series_sizes.sh CARRY_DIR OUT BUILD N [N ...]
set -uo pipefail
C=$1 OUT=$2 B=$3
shift 3
W=${TMPDIR:-/tmp}/drift-sizes-bin R=$OUT/json
. "$(dirname "$0")/carried_bins.sh" "$C" "$W" "$R"
mv "$R/device.txt" "$OUT/device.txt"
for n in "$@"; do
  for f in grid grid-series; do
    timeout 60 "$W/$B" bench step --particles 1e8 --precision float64,float32 --steps 300 --order cells \
      --field "$f" --grid "$n" --json "$R/$f-$n.json" 2>&1 | tail -n +3 | grep -v waited |
      sed "s/^/$f $n: /" | tee -a "$OUT/sizes.txt" | cut -c1-120
  done
done
tar czf "$OUT/json.tgz" -C "$R" .
if command -v ncu >/dev/null; then
  for f in grid grid-series; do
    timeout 90 ncu --kernel-name-base demangled -k regex:AdvanceKernel -c 1 \
      --metrics lts__t_sector_hit_rate.pct,l1tex__t_sector_hit_rate.pct,lts__t_sectors_srcunit_tex_op_read.sum,lts__t_sectors_srcunit_tex_op_read_lookup_miss.sum,l1tex__t_sectors_pipe_lsu_mem_global_op_ld.sum,gpu__time_duration.sum \
      "$W/$B" bench step --particles 1e8 --precision float64 --steps 2 --order cells --field "$f" --grid 1024 \
      > "$OUT/ncu-$f.txt" 2>&1 || echo "ncu $f failed"
    grep -E "hit_rate|sectors|duration" "$OUT/ncu-$f.txt" | sed "s/^/$f: /" | cut -c1-140
  done
fi
