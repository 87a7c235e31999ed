#!/usr/bin/env bash
# drift plan on a gridded field: it tries the field's models (interpolation/stride), each
# model's distance from the most faithful one (cubic, every node) grows with the stride, and
# its pick, run in full, meets the tolerance against that model run with DP5 at 1/8 of the
# pick's dt (docs/ACCURACY.md, "drift plan"). Fails (exit 1) where it does not.
#   tests/plan_grid.sh DRIFT_BIN SCENE TOLERANCE [--set k=v ...]
set -euo pipefail
BIN=$1 SCENE=$2 TOL=$3
shift 3
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
"$BIN" plan "$SCENE" --backend omp --set accuracy.tolerance="$TOL" "$@" --json "$W/plan.json" > "$W/plan.txt"
grep -E "^(drift plan|grid models|not tried|recommended)" "$W/plan.txt"
python3 - "$W/plan.json" > "$W/pick.txt" <<'PY'
import json
import sys
j = json.load(open(sys.argv[1]))
errs = {(c["interpolation"], c["stride"]): c["model_error"] for c in j["candidates"]}
print("model errors:", ", ".join(f"{i}/{s} {e:.3g}" for (i, s), e in sorted(errs.items())), file=sys.stderr)
assert errs[("cubic", 1)] == 0, errs
assert errs.get(("linear", 1), 0) > 0, errs
assert ("cubic", 2) in errs and ("linear", 2) in errs, errs
for interp in ("cubic", "linear"):
    e = [errs[(interp, s)] for s in sorted(s for i, s in errs if i == interp)]
    assert all(a < b for a, b in zip(e, e[1:])), f"{interp}: the model error does not grow with the stride: {e}"
r = j["recommended"]
prec, comp = ("float32", "kahan") if r["precision"] == "float32+kahan" else (r["precision"], "off")
print(r["integrator"], prec, comp, repr(r["dt"]), r["steps"], r["interpolation"], r["stride"],
      r.get("adaptive_tolerance", 1e-8))
PY
read -r m prec comp dt steps interp stride atol < "$W/pick.txt"
quiet=(--backend omp --set viz.every=0 --set output.pvtu_every=0 --set output.h5_every=0
       --set output.balance_chart=false --set output.progress_seconds=0 --set output.final_csv=final.csv)
"$BIN" run "$SCENE" --out "$W/pick" "$@" "${quiet[@]}" --set integrator="$m" --set precision="$prec" \
  --set compensation="$comp" --set adaptive.tolerance="$atol" --set time.dt="$dt" --set time.steps="$steps" \
  --set field.interpolation="$interp" --set field.stride="$stride" > /dev/null
fine_dt=$(python3 -c "print(repr($dt / 8))")
"$BIN" run "$SCENE" --out "$W/ref" "$@" "${quiet[@]}" --set integrator=dp5 --set precision=float64 \
  --set time.dt="$fine_dt" --set time.steps=$((steps * 8)) --set field.interpolation=cubic \
  --set field.stride=1 > /dev/null
python3 - "$W/pick/final.csv" "$W/ref/final.csv" "$TOL" <<'PY'
import csv
import math
import sys
def read(path):
    return {r["id"]: (float(r["x"]), float(r["y"])) for r in csv.DictReader(open(path))}
a, b = read(sys.argv[1]), read(sys.argv[2])
assert a.keys() == b.keys(), "the runs hold different particles"
worst = max(math.dist(a[k], b[k]) for k in a)
tol = float(sys.argv[3])
print(f"the pick's largest distance from cubic/1 (DP5 at dt/8), {len(a)} particles: {worst:.3g} (tolerance {tol:g})")
sys.exit(0 if worst <= tol else 1)
PY
