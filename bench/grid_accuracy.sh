#!/usr/bin/env bash
# Which grid does a tolerance need? The RK4 vortex (T = 4) to t = 2 from a series sampled
# on n x n nodes every 8/(n - 1) in time (drift field sample), bilinear and bicubic, against
# a reference run on the formula (dt = 0.0005), beside the error of RK4 on the formula itself
# at two time steps. Writes OUT/grid_accuracy.csv and its chart (docs/ACCURACY.md).
#   bench/grid_accuracy.sh BUILD_DIR OUT_DIR
set -euo pipefail
B=${1:-build}/bin
OUT=${2:-bench/results/grid-accuracy}
mkdir -p "$OUT"
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
cat > "$W/s.toml" <<'TOML'
[particles]
count = 2000
[field]
type = "vortex"
period = 4.0
[time]
dt = 0.005
steps = 400
[output]
progress_seconds = 0
final_csv = "final.csv"
TOML
run() {  # out, then --set arguments
  local out=$1
  shift
  "$B/drift" run "$W/s.toml" --backend omp --out "$W/$out" "$@" >/dev/null 2>&1
}
run ref --set time.dt=0.0005 --set time.steps=4000
for dt in 0.02 0.005; do
  run "formula-$dt" --set time.dt=$dt --set time.steps=$(python3 -c "print(round(2/$dt))")
done
for n in 17 33 65 129 257; do
  every=$(python3 -c "print(8/($n-1))")
  frames=$(python3 -c "print(round(2/(8/($n-1))) + 1)")
  "$B/drift" field sample "$W/s.toml" --nx "$n" --ny "$n" --frames "$frames" --every "$every" --out "$W/g$n/v.pvd" >/dev/null 2>&1
  for scheme in linear cubic; do
    run "grid-$n-$scheme" --set field.type=grid --set "field.file=g$n/v.pvd" --set field.interpolation=$scheme
  done
done
python3 - "$W" "$OUT/grid_accuracy.csv" <<'PY'
import csv, math, sys
w, out = sys.argv[1], sys.argv[2]
def load(name):
    return {r["id"]: (float(r["x"]), float(r["y"])) for r in csv.DictReader(open(f"{w}/{name}/final.csv"))}
ref = load("ref")
def err(name):
    p = load(name)
    return max(math.hypot(p[k][0] - ref[k][0], p[k][1] - ref[k][1]) for k in ref)
rows = []
formula = {dt: err(f"formula-{dt}") for dt in ("0.02", "0.005")}
for n in (17, 33, 65, 129, 257):
    for scheme, label in (("linear", "grid bilinear"), ("cubic", "grid bicubic")):
        rows.append((n, label, err(f"grid-{n}-{scheme}")))
    for dt, e in formula.items():
        rows.append((n, f"formula dt {dt}", e))
with open(out, "w", newline="") as f:
    cw = csv.writer(f, lineterminator="\n")
    cw.writerow(["nodes_per_side", "field", "max_error"])
    for r in rows:
        cw.writerow([r[0], r[1], f"{r[2]:.6g}"])
PY
"$B/drift" chart csv "$OUT/grid_accuracy.csv" --x nodes_per_side --y max_error --group field --log-x --log-y \
  --title "RK4 vortex to t = 2: a grid's error against the formula's" --x-label "grid nodes per side (frames every 8/(n-1))" \
  --y-label "largest position error" --png "$OUT/grid_accuracy.png" >/dev/null
cat "$OUT/grid_accuracy.csv"
