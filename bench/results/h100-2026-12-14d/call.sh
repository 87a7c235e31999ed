#!/usr/bin/env bash
# B (main before this round: 615b93c), M (B with a balance of counts on small grids cut in
# both axes before one migration, room for 1.1 x the mean on every rank from the start, and
# store growth copying only the slots in use), P (M with the one-off rounds through half
# windows, one filled while the other is read) and Q (P with a scan's pack for few owners
# listing each owner's leavers by a pass of its own: no sort) on the GPU: Q's CUDA tests;
# the first 1e8 balance of B, M, P and Q in turns (4 ranks, MPS, node copies,
# DRIFT_TRACE=0.0005); B and Q writing the same final.csv for a balanced vortex; then memory.order slots against cells
# beyond the strip (the uniform field on 4 ranks, the vortex with a balance every 100).
set -u
T0=$(date +%s); el() { echo $(( $(date +%s) - T0 )); }
O=$OUT; R=/tmp/o; mkdir -p $R
pack() { (cd $R && tar czf $O/all.tgz .); }
for t in base m1 p q; do tar -xJf .carry/gpu-$t.tar.xz; done
export LD_LIBRARY_PATH=$PWD/build-q/lib OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
for b in build-base build-m1 build-p build-q; do s=$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' $b/CMakeCache.txt); [ -e "$s" ] || { mkdir -p "$(dirname "$s")"; ln -s "$PWD" "$s"; }; done
nvidia-smi --query-gpu=name,memory.total,driver_version,clocks.max.sm --format=csv,noheader | tee $R/device.txt
. bench/mps.sh
mps_start || exit 1
BAL=(data/scenes/vortex.toml --backend cuda --set particles.count=100000000 --set particles.mean=[0.3,0.7]
     --set particles.sigma=0.08 --set time.steps=3 --set balance.mode=every --set migration.node_copy=on
     --set output.progress_seconds=0)
for round in 1 2; do
  for side in B M P Q; do
    bin=build-base/bin; [ $side = M ] && bin=build-m1/bin; [ $side = P ] && bin=build-p/bin; [ $side = Q ] && bin=build-q/bin
    rm -rf /tmp/bal
    DRIFT_TRACE=0.0005 timeout 60 mpirun --bind-to none -np 4 $bin/drift run "${BAL[@]}" --out /tmp/bal > /tmp/bal.log 2>&1 || { echo "bal $side FAILED"; tail -3 /tmp/bal.log; }
    grep 'drift trace' /tmp/bal.log > $R/balance-1e8-$side-round$round.log; cp /tmp/bal/balance.csv $R/balance-1e8-$side-round$round.csv; cp /tmp/bal/summary.json $R/summary-1e8-$side-round$round.json
    echo "balance $side round $round: $(tail -n +2 /tmp/bal/balance.csv | cut -d, -f1,4,7 | tr '\n' ' ')"
  done
  echo "t=$(el)"; pack
done
SAME=(data/scenes/vortex.toml --backend cuda --set particles.count=1000000 --set time.steps=200 --set balance.mode=every --set balance.every=50 --set output.final_csv=final.csv --set output.progress_seconds=0)
for side in B Q; do
  bin=build-base/bin; [ $side = Q ] && bin=build-q/bin
  rm -rf /tmp/same-$side; timeout 60 mpirun --bind-to none -np 4 $bin/drift run "${SAME[@]}" --out /tmp/same-$side > /tmp/same.log 2>&1 || { echo "same $side FAILED"; tail -3 /tmp/same.log; }
  cp /tmp/same-$side/summary.json $R/summary-same-$side.json
done
{ cmp /tmp/same-B/final.csv /tmp/same-Q/final.csv && echo "B and Q: final.csv the same bytes"; } | tee $R/same.txt
echo "t=$(el) same done"; pack
for t in test_node_copies:2 test_node_copies:4 test_migration:2 test_migration:4 test_balance:4; do
  n=${t%%:*}; np=${t##*:}
  timeout 100 mpirun --bind-to none -np $np build-q/bin/$n > $R/$n-np$np.log 2>&1; echo "$n np=$np rc=$? $(grep -c 'OK \]' $R/$n-np$np.log) ok"
done
echo "t=$(el) tests done"; pack
C=(--backend cuda --set memory.defrag=auto --set output.progress_seconds=0 --set particles.count=100000000 --set time.steps=300)
for scene in uniform vortex; do for o in slots cells; do
  extra=(--set time.dt=0.0025); [ $scene = vortex ] && extra=(--set balance.mode=every --set balance.every=100)
  rm -rf /tmp/r
  timeout 90 mpirun --bind-to none -np 4 build-q/bin/drift run data/scenes/$scene.toml "${C[@]}" "${extra[@]}" --set memory.order=$o --out /tmp/r > /tmp/r.log 2>&1 || { echo "$scene $o FAILED"; tail -3 /tmp/r.log; continue; }
  printf '{"label":"%s","summary":%s}\n' "$scene-$o" "$(tr -d '\n' < /tmp/r/summary.json)" >> $R/orders.jsonl
  echo "$scene $o: $(grep -o '"particle_steps_per_second": [0-9.e+]*' /tmp/r/summary.json)"
  [ $(el) -gt 240 ] && break 2
done; pack; done
mps_stop
echo "t=$(el) all done"; pack
