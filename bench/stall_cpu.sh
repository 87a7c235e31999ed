#!/usr/bin/env bash
# The float32 stall and compensation = "auto"'s rule (docs/ACCURACY.md): the rotation field
# in float32, 256 particles, 20,000 steps, the largest distance from the exact path, plain
# and Kahan-compensated, for dt from 1e-6 to 4e-3; then the vortex at dt = 0.01 (2,000 steps)
# against a float64 run.
#   bench/stall_cpu.sh DRIFT_BIN > stall.txt
set -euo pipefail
BIN=$1
W=$(mktemp -d)
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
here=$(cd "$(dirname "$0")/.." && pwd)
run() {  # scene precision compensation dt steps out
  "$BIN" run "$here/data/scenes/$1.toml" --out "$6" --overwrite --set precision=$2 --set compensation=$3 \
    --set time.dt=$4 --set time.steps=$5 --set particles.count=256 --set viz.every=0 --set output.pvtu_every=0 \
    --set output.balance_chart=false --set output.initial_csv=i.csv --set output.final_csv=f.csv \
    --set balance.mode=off >/dev/null 2>&1
}
echo "rotation float32, 20000 steps: dt bits_kept error_plain error_kahan"
for dt in 1e-6 4e-6 1.6e-5 6.4e-5 2.56e-4 1e-3 4e-3; do
  run rotation float32 off $dt 20000 "$W/p"
  run rotation float32 kahan $dt 20000 "$W/k"
  python3 - "$W" $dt 20000 <<'PY'
import csv, math, sys
w, dt, n = sys.argv[1], float(sys.argv[2]), int(sys.argv[3])
t, T = dt * n, 1.0  # exact path: x0 - (T/pi) sin(pi t/T), y0 + (T/pi)(1 - cos(pi t/T)), periodic
def err(d):
    ini = {r['id']: (float(r['x']), float(r['y'])) for r in csv.DictReader(open(f'{w}/{d}/i.csv'))}
    e = 0.0
    for r in csv.DictReader(open(f'{w}/{d}/f.csv')):
        x0, y0 = ini[r['id']]
        ex = (x0 - T / math.pi * math.sin(math.pi * t / T)) % 1
        ey = (y0 + T / math.pi * (1 - math.cos(math.pi * t / T))) % 1
        dx, dy = abs(float(r['x']) - ex), abs(float(r['y']) - ey)
        e = max(e, math.hypot(min(dx, 1 - dx), min(dy, 1 - dy)))
    return e
print(f"{dt:g} {math.log2(dt / 2**-23):.2f} {err('p'):.3g} {err('k'):.3g}")
PY
done
echo "vortex, dt 0.01, 2000 steps, against float64: error_plain error_kahan"
run vortex float64 off 0.01 2000 "$W/r"
run vortex float32 off 0.01 2000 "$W/p"
run vortex float32 kahan 0.01 2000 "$W/k"
python3 - "$W" <<'PY'
import csv, math, sys
w = sys.argv[1]
rd = lambda d: {r['id']: (float(r['x']), float(r['y'])) for r in csv.DictReader(open(f'{w}/{d}/f.csv'))}
r = rd('r')
print(' '.join('%.3g' % max(math.dist(a[i], r[i]) for i in r) for a in (rd('p'), rd('k'))))
PY
rm -rf "$W"
