#!/usr/bin/env bash
# ParaView itself opens a run's outputs (tests/paraview_opens.py): a 2-rank vortex run
# with H5Part snapshots and the PVTU series (with the attributes age and speed), a gridded field (data/gyre), the run's
# ParaView script, and a screenshot. Needs ParaView's pvbatch with its Python modules:
# python3-paraview, or its files unpacked into a folder named by DRIFT_PARAVIEW_PYTHONPATH
# (where python3-paraview cannot be installed next to libvtk9-dev: docs/TESTING.md).
# Without them it exits 77 (ctest: skipped); with DRIFT_REQUIRE_PARAVIEW=1 it fails.
#   paraview_opens.sh DRIFT MPIEXEC SCENE DATA_DIR TEST_SCRIPT
set -uo pipefail
drift=$1 mpiexec=$2 scene=$3 data=$4 script=$5
skip() {
  echo "paraview_opens: $1"
  [ "${DRIFT_REQUIRE_PARAVIEW:-0}" = 1 ] && exit 1
  exit 77
}
pvbatch=${DRIFT_PVBATCH:-$(command -v pvbatch || true)}
[ -n "$pvbatch" ] || skip "skipped: no pvbatch (Debian: apt-get install --no-install-recommends paraview)"
if [ -n "${DRIFT_PARAVIEW_PYTHONPATH:-}" ]; then
  export PYTHONPATH=$DRIFT_PARAVIEW_PYTHONPATH${PYTHONPATH:+:$PYTHONPATH}
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
x=()
[ -n "${DISPLAY:-}" ] || x=(xvfb-run -a -s "-screen 0 1280x1024x24")
printf "import os\nimport paraview.simple\nos._exit(0)\n" > "$work/check.py"
"${x[@]}" "$pvbatch" "$work/check.py" > "$work/check.log" 2>&1 ||
  skip "skipped: pvbatch cannot import paraview.simple (python3-paraview, or DRIFT_PARAVIEW_PYTHONPATH): $(tail -1 "$work/check.log")"
source "$(dirname "$0")/plain_vortex.sh"
"$mpiexec" -np 2 "$drift" run "$scene" --out "$work/run" "${plain_vortex[@]}" --set output.h5_every=200 \
  --set output.pvtu_every=200 --set output.progress_seconds=0 --set 'particles.attributes=["age", "speed"]' > "$work/run.log" 2>&1 || { cat "$work/run.log"; exit 1; }
state=()
[ -f "$work/run/open_in_paraview.py" ] && state=("$work/run/open_in_paraview.py")
"${x[@]}" "$pvbatch" "$script" "$work/run" 4096 5 "$data/gyre/gyre.pvd" 21 "$work/shot.png" "${state[@]}" \
  > "$work/pv.log" 2>&1
code=$?
grep -E "^(ok|FAIL) |failure" "$work/pv.log"
[ $code -eq 0 ] || { echo "paraview_opens: pvbatch exited with $code"; tail -20 "$work/pv.log"; exit 1; }
