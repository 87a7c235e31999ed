#!/usr/bin/env bash
# S (as in -14b) on the GPU: memory.order "slots" against "cells" in turns beyond the strip:
# the uniform field on 4 ranks sharing the GPU through MPS (u = v = 1, dt = 0.0025: about
# 1 % crossing two edges a step), and the vortex with a balance every 100 steps, 1e8
# particles in all, 300 steps, one round.
set -u
O=$OUT; R=/tmp/o; mkdir -p $R
pack() { (cd $R && tar czf $O/all.tgz .); }
tar -xJf .carry/gpu-s.tar.xz
export LD_LIBRARY_PATH=$PWD/build-gpu/lib OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
s=$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' build-gpu/CMakeCache.txt); [ -e "$s" ] || { mkdir -p "$(dirname "$s")"; ln -s "$PWD" "$s"; }
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee $R/device.txt
. bench/mps.sh
mps_start || exit 1
C=(--backend cuda --set memory.defrag=auto --set output.progress_seconds=0 --set particles.count=100000000 --set time.steps=300)
for round in 1; do for scene in uniform vortex; do for o in slots cells; do
  extra=(--set time.dt=0.0025); [ $scene = vortex ] && extra=(--set balance.mode=every --set balance.every=100)
  rm -rf /tmp/r
  timeout 90 mpirun --bind-to none -np 4 build-gpu/bin/drift run data/scenes/$scene.toml "${C[@]}" "${extra[@]}" --set memory.order=$o --out /tmp/r > /tmp/r.log 2>&1 || { echo "$scene $o FAILED"; tail -3 /tmp/r.log; continue; }
  printf '{"label":"%s","summary":%s}\n' "$scene-$o-round$round" "$(tr -d '\n' < /tmp/r/summary.json)" >> $R/runs.jsonl
  echo "$scene $o round $round: $(grep -o '"particle_steps_per_second": [0-9.e+]*' /tmp/r/summary.json)"
done; done; pack; done
mps_stop
pack
