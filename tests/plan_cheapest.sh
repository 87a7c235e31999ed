#!/usr/bin/env bash
# Does `drift plan` pick the cheapest? Runs the plan, then every candidate it lists as
# meeting the tolerance in full (REPS runs each, interleaved, the fastest counted; outputs
# off), and prints each one's predicted and measured seconds and the pick's measured time over
# the fastest one's (docs/ACCURACY.md, "drift plan"). Fails (exit 1) where that exceeds LIMIT
# (default 1.10: within 10 % of the cheapest).
#   tests/plan_cheapest.sh DRIFT_BIN SCENE TOLERANCE [--set k=v ...]
set -euo pipefail
BIN=$1 SCENE=$2 TOL=$3
shift 3
REPS=${REPS:-3}
W=$(mktemp -d)
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
"$BIN" plan "$SCENE" --backend omp --set accuracy.tolerance="$TOL" "$@" > "$W/plan.txt"
head -2 "$W/plan.txt"
# method prec [field] dt steps error seconds verdict...: the pick and those that meet the
# tolerance (a grid's plan has the field column: interpolation/stride; "-" elsewhere)
awk '$1 == "method" {g = ($3 == "field")}
     /<- recommended|meets it at/ {f = g ? $3 : "-"; o = g ? 1 : 0
       print $1, $2, f, $(3 + o), $(4 + o), $(5 + o), $(6 + o), ($(7 + o) == "<-") ? "pick" : "-"}' \
  "$W/plan.txt" > "$W/cands.txt"
tol_of() { grep -o 'adaptive.tolerance=[^ ]*' "$W/plan.txt" | head -1 | cut -d= -f2; }
declare -A best
for rep in $(seq "$REPS"); do
  i=0
  while read -r m p field dt steps err secs pick; do
    i=$((i + 1))
    prec=${p%+kahan} comp=off
    [ "$p" = float32+kahan ] && comp=kahan
    extra=()
    [ "$m" = rk45 ] && extra=(--set adaptive.tolerance="$(awk -v t="$TOL" 'BEGIN{print t/50}')")
    [ "$field" != - ] && extra+=(--set field.interpolation="${field%/*}" --set field.stride="${field#*/}")
    "$BIN" run "$SCENE" --out "$W/run" --overwrite --backend omp "$@" --set integrator="$m" --set precision="$prec" \
      --set compensation="$comp" --set time.dt="$dt" --set time.steps="$steps" --set viz.every=0 \
      --set output.pvtu_every=0 --set output.h5_every=0 --set output.balance_chart=false \
      --set output.progress_seconds=0 "${extra[@]}" > /dev/null 2>&1
    s=$(python3 -c "import json;print(json.load(open('$W/run/summary.json'))['wall_seconds'])")
    old=${best[$i]:-}
    if [ -z "$old" ] || python3 -c "import sys; sys.exit(0 if $s < $old else 1)"; then best[$i]=$s; fi
  done < "$W/cands.txt"
done
i=0
printf "%-6s %-13s %-9s %10s %8s %12s %12s %s\n" method prec field dt steps "pred. s" "measured s" ""
while read -r m p field dt steps err secs pick; do
  i=$((i + 1))
  printf "%-6s %-13s %-9s %10s %8s %12s %12.4g %s\n" "$m" "$p" "$field" "$dt" "$steps" "$secs" "${best[$i]}" "$pick"
  echo "${best[$i]} $pick" >> "$W/m.txt"
done < "$W/cands.txt"
python3 - "$W/m.txt" "${LIMIT:-1.10}" <<'PY'
import sys
rows = [l.split() for l in open(sys.argv[1])]
fastest = min(float(r[0]) for r in rows)
pick = [float(r[0]) for r in rows if r[1] == 'pick'][0]
print(f"the pick's measured time over the fastest one's: {pick / fastest:.3f} (limit {sys.argv[2]})")
sys.exit(0 if pick <= float(sys.argv[2]) * fastest else 1)
PY
code=$?
rm -rf "$W"
exit $code
