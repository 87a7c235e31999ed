#!/usr/bin/env bash
# Everything measured on the GPU machine in one call (docs/BENCHMARKS.md):
# the test suite on the CUDA build, the baselines, and drift's own runs.
#   bench/gpu_run.sh BUILD_DIR OUT_DIR [PART...]
#   parts: tests baseline omp vortex uniform histogram balance rotation step profile accuracy io crossing
#          mps nodecopy fig19 weights stall comm balancetrace share overlap kernels
#   (default: tests baseline vortex uniform)
set -uo pipefail
B=${1:-build-gpu}/bin
OUT=${2:-/tmp/drift-bench}
shift 2 || true
parts=${*:-tests baseline vortex uniform}
want() { [[ " $parts " == *" $1 "* ]]; }
. "$(dirname "$0")/mps.sh"
. "$(dirname "$0")/ncu.sh"
mkdir -p "$OUT"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$OUT/device.txt"
nproc >> "$OUT/device.txt"
# Libraries this machine lacks travel in BUILD_DIR/lib (parallel HDF5 and its codecs).
export LD_LIBRARY_PATH="$B/../lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
ldd "$B/drift" | grep 'not found' && exit 1
# The tests were built with absolute paths into the source tree.
src=$(cd "$(dirname "$0")/.." && pwd)
built_src=$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' "$B/../CMakeCache.txt")
[ -e "$built_src" ] || { mkdir -p "$(dirname "$built_src")" && ln -s "$src" "$built_src"; }

if want tests; then
{
  echo "== tests"
  "$B/test_units" --gtest_brief=1
  OMP_NUM_THREADS=8 "$B/test_accuracy" --gtest_brief=1
  OMP_NUM_THREADS=8 "$B/test_backends" --gtest_brief=1
  OMP_NUM_THREADS=4 mpirun -np 2 "$B/test_backends" --gtest_brief=1
  for np in 1 2 3 4 6; do OMP_NUM_THREADS=2 mpirun -np $np "$B/test_migration" --gtest_brief=1 || echo "migration np$np FAILED"; done
  for np in 1 2 4; do OMP_NUM_THREADS=2 mpirun -np $np "$B/test_node_copies" --gtest_brief=1 || echo "node copies np$np FAILED"; done
  for np in 1 4 6; do OMP_NUM_THREADS=2 mpirun -np $np "$B/test_balance" --gtest_brief=1 || echo "balance np$np FAILED"; done
  OMP_NUM_THREADS=4 mpirun -np 4 "$B/test_backends" --gtest_brief=1 || echo "backends np4 FAILED"
  "$B/test_cli" --gtest_brief=1
} > "$OUT/tests.log" 2>&1
grep -E 'PASSED|FAILED|cuda vs omp|Skipped' "$OUT/tests.log"
fi

if want baseline; then
"$B/drift-baseline" 100000000 20 > "$OUT/baseline.jsonl"
cat "$OUT/baseline.jsonl"
fi

runs="$OUT/runs.jsonl"
touch "$runs"
case_() {  # case_ LABEL NP drift-run-args...
  local label=$1 np=$2
  shift 2
  rm -rf /tmp/drift-run
  # --bind-to none: Open MPI binds a lone rank to one core, which would serialise its OpenMP threads.
  if mpirun --bind-to none -np "$np" "$B/drift" run "$@" --out /tmp/drift-run > /tmp/drift-run.log 2>&1; then
    printf '{"label":"%s","np":%d,"summary":%s}\n' "$label" "$np" "$(tr -d '\n' < /tmp/drift-run/summary.json)" >> "$runs"
    echo "$label np=$np: $(grep -o '"particle_steps_per_second": [0-9.e+]*' /tmp/drift-run/summary.json)"
  else
    echo "$label np=$np FAILED"; tail -5 /tmp/drift-run.log
  fi
}
V=data/scenes/vortex.toml
if want omp; then
for prec in float64 float32; do
  for n in 1000000 10000000; do
    OMP_NUM_THREADS=$(nproc) case_ "vortex-omp-$prec-$n" 1 $V --backend omp --set precision=$prec \
      --set particles.count=$n --set particles.sigma=0.15 --set time.steps=20 --set output.progress_seconds=0
  done
done
fi
if want vortex; then
for prec in float64 float32; do
  for n in 1000000 10000000 100000000; do
    steps=$((n >= 100000000 ? 50 : 200))
    case_ "vortex-cuda-$prec-$n" 1 $V --backend cuda --set precision=$prec --set particles.count=$n \
      --set particles.sigma=0.15 --set time.steps=$steps --set output.progress_seconds=0
  done
  for n in 1000000 10000000; do
    OMP_NUM_THREADS=$(nproc) case_ "vortex-omp-$prec-$n" 1 $V --backend omp --set precision=$prec \
      --set particles.count=$n --set particles.sigma=0.15 --set time.steps=20 --set output.progress_seconds=0
  done
done
fi
U=data/scenes/uniform.toml
if want uniform; then
# Several ranks sharing the one GPU: per-phase times with crossings every step.
for np in 1 2 4; do
  case_ "uniform-weak-4M-per-rank" $np $U --backend cuda --set particles.count=$((4194304 * np)) \
    --set memory.defrag=interval --set memory.sort_interval=250 --set output.progress_seconds=0
done
# Re-sort interval: the paper's model (auto) against a sweep (paper Figs. 8-11 redone, 4 ranks, 2^24).
for s in 10 50 250 1000000; do
  case_ "uniform-interval-$s" 4 $U --backend cuda --set particles.count=16777216 --set time.steps=1000 \
    --set time.dt=0.002 --set memory.defrag=interval --set memory.sort_interval=$s --set output.progress_seconds=0
done
case_ "uniform-auto" 4 $U --backend cuda --set particles.count=16777216 --set time.steps=1000 \
  --set time.dt=0.002 --set memory.defrag=auto --set memory.sort_interval=100 --set output.progress_seconds=0
case_ "uniform-compact" 4 $U --backend cuda --set particles.count=16777216 --set time.steps=1000 \
  --set time.dt=0.002 --set memory.defrag=compact --set output.progress_seconds=0
fi
if want histogram; then
# Paper Fig. 16: 16,777,216 particles into 10 and 1,024 cells (and more), every method.
"$B/drift" bench histogram --backend cuda --particles 16777216 --cells 10,256,1024,4096,65536 --reps 20 \
  --json "$OUT/histogram-cuda-16M.json"
"$B/drift" bench histogram --backend cuda --particles 100000000 --cells 1024 --reps 10 \
  --json "$OUT/histogram-cuda-1e8.json"
OMP_NUM_THREADS=$(nproc) "$B/drift" bench histogram --backend omp --particles 16777216 --cells 10,1024 --reps 5 \
  --json "$OUT/histogram-omp-16M.json"
fi
B4=data/scenes/vortex.toml
if want balance; then
# One balance of a Gaussian blob (almost all particles on one rank) by phase.
# Three balances (steps 1-3): the first moves most particles, the later ones few;
# balance.csv has the slowest rank's seconds for each.
for n in 10000000 100000000; do
  for h in privatized atomic reduction; do
    case_ "balance-once-$n-$h" 4 $B4 --backend cuda --set particles.count=$n --set particles.mean=[0.3,0.7] \
      --set particles.sigma=0.08 --set time.steps=3 --set balance.mode=every --set balance.histogram=$h \
      --set output.progress_seconds=0
    cp /tmp/drift-run/balance.csv "$OUT/balance-once-$n-$h.csv" 2>/dev/null
  done
done
case_ "balance-once-10000000-16ranks" 16 $B4 --backend cuda --set particles.count=10000000 \
  --set particles.mean=[0.3,0.7] --set particles.sigma=0.08 --set time.steps=1 --set balance.mode=every \
  --set output.progress_seconds=0
# Paper Fig. 17 on the GPU: the vortex with a balance every step vs none, 16 ranks sharing it.
for mode in every off; do
  case_ "vortex-balanced-16-$mode" 16 data/scenes/vortex_balanced.toml --backend cuda \
    --set particles.count=1000000 --set balance.mode=$mode --set output.progress_seconds=0
  cp /tmp/drift-run/balance.csv "$OUT/vortex-balanced-16-$mode.csv" 2>/dev/null
done
fi
R=data/scenes/rotation_balanced.toml
if want rotation; then
# Paper §6.2 / Fig. 19: the Gaussian rotation with the eq. 28 trigger vs no balancing.
for mode in threshold off; do
  # Off the 2 x 2 corner, so that one rank starts with most of the blob.
  case_ "rotation-cuda-4-$mode" 4 $R --backend cuda --set particles.count=10000000 --set time.steps=2000 \
    --set particles.mean=[0.3,0.3] --set balance.mode=$mode --set output.progress_seconds=0
  OMP_NUM_THREADS=1 case_ "rotation-omp-16-$mode" 16 $R --backend omp --set particles.count=1000000 \
    --set time.steps=1000 --set balance.mode=$mode --set output.progress_seconds=0
done
fi
if want step; then
# drift bench step: one rank, 1e6 to 1e9, both precisions, single and fused launches.
"$B/drift" bench step --backend cuda --particles 1e6,1e7,1e8,1e9 --precision float64,float32,float32+fast \
  --steps 50 --json "$OUT/step-cuda.json"
"$B/drift" bench step --backend cuda --particles 1e8 --precision float64,float32,float32+fast --steps 100 --fused 10 \
  --json "$OUT/step-cuda-fused10.json"
OMP_NUM_THREADS=$(nproc) "$B/drift" bench step --backend omp --particles 1e6,1e7 --precision float64,float32 \
  --steps 10 --json "$OUT/step-omp.json"
# A field without trigonometry (rotation: uniform in space) is bound by memory on both backends.
"$B/drift" bench step --backend cuda --field rotation --particles 1e8,1e9 --precision float64,float32 \
  --steps 50 --json "$OUT/step-cuda-rotation.json"
OMP_NUM_THREADS=$(nproc) "$B/drift" bench step --backend omp --field rotation --particles 1e7,1e8 \
  --precision float64,float32 --steps 10 --json "$OUT/step-omp-rotation.json"
fi
if want profile; then
# What limits the advance: FP64 pipe and DRAM utilisation of drift's advance and of the plain kernel.
M=sm__pipe_fp64_cycles_active.avg.pct_of_peak_sustained_active,sm__inst_executed_pipe_fp64.avg.pct_of_peak_sustained_active,dram__throughput.avg.pct_of_peak_sustained_elapsed,sm__throughput.avg.pct_of_peak_sustained_elapsed,sm__warps_active.avg.pct_of_peak_sustained_active,launch__registers_per_thread,gpu__time_duration.sum
for prec in float64 float32; do
  timeout 120 ncu --kernel-name regex:transform_select --launch-skip 3 --launch-count 1 --metrics $M \
    "$B/drift" bench step --backend cuda --particles 1e7 --precision $prec --steps 4 > "$OUT/ncu-advance-$prec.txt" 2>&1
done
timeout 120 ncu --kernel-name regex:plain_rk4 --launch-skip 2 --launch-count 2 --metrics $M \
  "$B/drift-baseline" 10000000 4 > "$OUT/ncu-plain.txt" 2>&1
grep -hE "transform_select|plain_rk4|fp64|dram__|sm__throughput|warps_active|registers|duration" "$OUT"/ncu-*.txt | head -60
fi
if want accuracy; then
# Work against precision on the GPU (docs/ACCURACY.md), and the float32 stall with and without compensation.
"$B/drift" bench accuracy --backend cuda --particles 1000000 --steps 25,50,100,200,400,800,1600 \
  --precision float64,float32,float32+fast,float32+kahan --csv "$OUT/accuracy-cuda-1e6.csv" | tail -5
# The float32 stall (rotation, t = 0.7): dt down to 1e-6 for float64, float32, float32 + Kahan.
"$B/drift" bench accuracy --backend cuda --scenes rotation --integrators rk4 --particles 100000 \
  --precision float64,float32,float32+kahan --steps 70,700,7000,70000,700000 \
  --csv "$OUT/accuracy-cuda-stall.csv" | tail -4
for c in off kahan; do
  case_ "rotation-float32-dt1e-6-$c" 1 data/scenes/rotation.toml --backend cuda --set precision=float32 \
    --set compensation=$c --set particles.count=10000000 --set time.dt=1e-6 --set time.steps=10000 \
    --set output.progress_seconds=0
done
fi
if want io; then
# What a frame costs before rendering (binning on the device + reduce), and checkpoints of 1e8.
"$B/drift" bench frame --backend cuda --particles 1e4,1e6,1e8 --reps 10 --json "$OUT/frame-cuda.json"
for ck in 0 1; do
  rm -rf /tmp/drift-ck
  t0=$(date +%s.%N)
  "$B/drift" run $V --backend cuda --out /tmp/drift-ck --set particles.count=100000000 --set time.steps=2 \
    --set checkpoint.every=$ck --set output.progress_seconds=0 > /tmp/drift-ck.log 2>&1 || tail -3 /tmp/drift-ck.log
  t1=$(date +%s.%N)
  echo "checkpoint.every=$ck: 1e8 particles, 2 steps: $(awk -v a=$t0 -v b=$t1 'BEGIN{print b-a}') s wall" | tee -a "$OUT/checkpoint.txt"
done
ls -la /tmp/drift-ck/checkpoints | tee -a "$OUT/checkpoint.txt"
t0=$(date +%s.%N)
"$B/drift" run $V --backend cuda --out /tmp/drift-ck --restart /tmp/drift-ck/checkpoints \
  --set particles.count=100000000 --set time.steps=2 --set output.progress_seconds=0 > /tmp/drift-ck.log 2>&1 || tail -3 /tmp/drift-ck.log
t1=$(date +%s.%N)
echo "restart of 1e8 (read + exchange, 0 steps): $(awk -v a=$t0 -v b=$t1 'BEGIN{print b-a}') s wall" | tee -a "$OUT/checkpoint.txt"
# CUDA restart on another rank count, bitwise against the uninterrupted run.
rm -rf /tmp/drift-a /tmp/drift-b
mpirun -np 2 "$B/drift" run $V --backend cuda --out /tmp/drift-a --set particles.count=1000000 --set time.steps=40 \
  --set output.final_csv=f.csv --set output.progress_seconds=0 > /dev/null 2>&1
mpirun -np 2 "$B/drift" run $V --backend cuda --out /tmp/drift-b --set particles.count=1000000 --set time.steps=20 \
  --set checkpoint.every=20 --set output.progress_seconds=0 > /dev/null 2>&1
mpirun -np 3 "$B/drift" run $V --backend cuda --out /tmp/drift-b --restart /tmp/drift-b/checkpoints \
  --set particles.count=1000000 --set time.steps=40 --set output.final_csv=f.csv --set output.progress_seconds=0 > /dev/null 2>&1
cmp /tmp/drift-a/f.csv /tmp/drift-b/f.csv && echo "cuda restart 2 -> 3 ranks: final state identical" | tee -a "$OUT/checkpoint.txt" \
  || echo "cuda restart 2 -> 3 ranks: DIFFERENT" | tee -a "$OUT/checkpoint.txt"
fi
if want crossing; then
# About 1 % of the particles cross a subdomain edge per step (uniform field, dt 0.0025, 2 x 2).
for np in 1 4; do
  case_ "crossing-1pct-np$np" $np $U --backend cuda --set particles.count=$((4194304 * np)) --set time.dt=0.0025 \
    --set time.steps=400 --set memory.defrag=auto --set output.progress_seconds=0
done
fi
if want mps; then
# The 1 % crossing step with the GPU shared through CUDA MPS (kernels of the 4 ranks run side by
# side instead of time-slicing): 4 ranks of 4,194,304 against 1 rank of all 16,777,216 (no crossing).
if mps_start; then
  case_ "crossing-1pct-mps-np1-16M" 1 $U --backend cuda --set particles.count=16777216 --set time.dt=0.0025 \
    --set time.steps=400 --set memory.defrag=auto --set output.progress_seconds=0
  for np in 1 4; do
    case_ "crossing-1pct-mps-np$np" $np $U --backend cuda --set particles.count=$((4194304 * np)) \
      --set time.dt=0.0025 --set time.steps=400 --set memory.defrag=auto --set output.progress_seconds=0
  done
  mps_stop
fi
fi
if want nodecopy; then
# Ranks sharing the GPU exchange through MPI (pinned host staging: this Open MPI is not
# CUDA-aware) or by node copies (CUDA IPC, migration.node_copy), in turns, time-sliced
# and under CUDA MPS: the 1 % crossing step (against one rank of all the particles, no
# crossing) and one balance of 1e8 particles (4 ranks, a blob on one of them).
nodecopy_runs() {  # nodecopy_runs TAG
  case_ "nodecopy-$1-np1-16M" 1 $U --backend cuda --set particles.count=16777216 --set time.dt=0.0025 \
    --set time.steps=400 --set memory.defrag=auto --set output.progress_seconds=0
  for round in 1 2; do
    for nc in off on; do
      for np in 2 4; do
        case_ "nodecopy-$1-crossing-$nc-round$round-np$np" $np $U --backend cuda \
          --set particles.count=$((4194304 * np)) --set time.dt=0.0025 --set time.steps=400 \
          --set memory.defrag=auto --set migration.node_copy=$nc --set output.progress_seconds=0
      done
    done
  done
  for nc in off on; do
    case_ "nodecopy-$1-balance-1e8-$nc" 4 $B4 --backend cuda --set particles.count=100000000 \
      --set particles.mean=[0.3,0.7] --set particles.sigma=0.08 --set time.steps=3 --set balance.mode=every \
      --set migration.node_copy=$nc --set output.progress_seconds=0
    cp /tmp/drift-run/balance.csv "$OUT/nodecopy-$1-balance-1e8-$nc.csv" 2>/dev/null
  done
}
if mps_start; then
  OMP_NUM_THREADS=4 mpirun -np 4 "$B/test_backends" --gtest_brief=1 --gtest_filter='*NodeCopies*' \
    > "$OUT/nodecopy-mps-test.log" 2>&1 && echo "node copy test under MPS, 4 ranks: passed" \
    || { echo "node copy test under MPS, 4 ranks: FAILED"; tail -20 "$OUT/nodecopy-mps-test.log"; }
  nodecopy_runs mps
  mps_stop
fi
nodecopy_runs sliced
fi
if want fig19; then
# Paper Fig. 19 and Table 1: the Gaussian rotation with the eq. 28 trigger against no balancing,
# on 1-16 CPU ranks (one core each) and on 1-4 ranks sharing the GPU through CUDA MPS.
for mode in threshold off; do
  for np in 1 2 4 8 16; do
    OMP_NUM_THREADS=1 case_ "fig19-omp-$mode-np$np" $np $R --backend omp --set particles.count=1000000 --set particles.mean=[0.3,0.3] \
      --set time.steps=1000 --set balance.mode=$mode --set output.progress_seconds=0
  done
done
if mps_start; then
  for mode in threshold off; do
    for np in 1 2 4; do
      case_ "fig19-cuda-mps-$mode-np$np" $np $R --backend cuda --set particles.count=10000000 \
        --set time.steps=2000 --set particles.mean=[0.3,0.3] --set balance.mode=$mode --set output.progress_seconds=0
    done
  done
  mps_stop
fi
fi
if want weights; then
# balance.weight = time on unequal ranks: rank 0 has 1 OpenMP thread, ranks 1-3 have 4 each.
# Balancing counts leaves rank 0 the slowest; balancing work gives it fewer particles.
for w in count time; do
  rm -rf /tmp/drift-w
  args=(run $V --backend omp --out /tmp/drift-w --set particles.count=2000000 --set particles.distribution=uniform
        --set time.steps=300 --set balance.mode=every --set balance.every=50 --set balance.weight=$w
        --set output.progress_seconds=0)
  if mpirun --bind-to none -np 1 -x OMP_NUM_THREADS=1 "$B/drift" "${args[@]}" : \
       -np 3 -x OMP_NUM_THREADS=4 "$B/drift" "${args[@]}" > /tmp/drift-run.log 2>&1; then
    printf '{"label":"%s","np":%d,"summary":%s}\n' "weights-omp-1-4-4-4-$w" 4 "$(tr -d '\n' < /tmp/drift-w/summary.json)" >> "$runs"
    echo "weight=$w: $(grep -o '"particle_steps_per_second": [0-9.e+]*' /tmp/drift-w/summary.json)"
  else
    echo "weight=$w FAILED"; tail -5 /tmp/drift-run.log
  fi
done
fi
if want stall; then
# Compensated float32 at dt = 1e-6 over 700,000 steps: the CUDA and the OpenMP backend, same particles.
for b in cuda omp; do
  OMP_NUM_THREADS=$(nproc) timeout 150 "$B/drift" bench accuracy --backend $b --scenes rotation --integrators rk4 \
    --particles 2000 --precision float32+kahan --steps 700000 --csv "$OUT/stall-$b-2000.csv" | tail -1
done
fi
if want comm; then
# MPI latency and bandwidth between two ranks (host buffers), and the staging copies' cost per exchange.
mpirun -np 2 "$B/drift" bench comm --reps 20 --json "$OUT/comm-np2.json"
fi
if want balancetrace; then
# One balance of 1e8 particles (4 ranks under MPS, a blob on one of them) with DRIFT_TRACE:
# every step of the exchange and every phase that takes 2 ms or more, by rank.
if mps_start; then
  for nc in on off; do
    DRIFT_TRACE=0.002 case_ "balancetrace-1e8-$nc" 4 $B4 --backend cuda --set particles.count=100000000 \
      --set particles.mean=[0.3,0.7] --set particles.sigma=0.08 --set time.steps=3 --set balance.mode=every \
      --set migration.node_copy=$nc --set output.progress_seconds=0
    grep 'drift trace' /tmp/drift-run.log > "$OUT/balancetrace-1e8-$nc.log"
    cp /tmp/drift-run/balance.csv "$OUT/balancetrace-1e8-$nc.csv" 2>/dev/null
  done
  mps_stop
fi
fi
if want share; then
# What 1 % crossing a step costs (docs/BENCHMARKS.md): 4 ranks under MPS at 4.2M and 25M a rank,
# with dt = 0.0025 (about 1 % crossing) against the same ranks at dt = 1e-9 (nothing crosses) and
# against one rank of all; and the same with each rank held to a quarter of the SMs.
if mps_start; then
  S=(--backend cuda --set time.steps=1200 --set memory.defrag=auto --set output.progress_seconds=0)
  for round in 1 2; do
    for per in 4194304 25000000; do
      case_ "share-np1-$((4 * per))-round$round" 1 $U "${S[@]}" --set particles.count=$((4 * per)) --set time.dt=0.0025
      for dt in 0.0025 1e-9; do
        case_ "share-np4-$per-dt$dt-round$round" 4 $U "${S[@]}" --set particles.count=$((4 * per)) --set time.dt=$dt
        CUDA_MPS_ACTIVE_THREAD_PERCENTAGE=25 case_ "share-np4-$per-dt$dt-sm25-round$round" 4 $U "${S[@]}" \
          --set particles.count=$((4 * per)) --set time.dt=$dt
      done
    done
  done
  mps_stop
fi
fi
if want overlap; then
# The exchange completed behind the next advance (migration.overlap) against overlap off, with and
# without crossing, 4 ranks under MPS at 4.2M and 25M a rank, with all SMs and a quarter each.
if mps_start; then
  S=(--backend cuda --set time.steps=1200 --set memory.defrag=auto --set output.progress_seconds=0)
  for round in 1 2; do
    for per in 4194304 25000000; do
      for dt in 0.0025 1e-9; do
        for ov in on off; do
          for sm in 100 25; do
            CUDA_MPS_ACTIVE_THREAD_PERCENTAGE=$sm case_ "overlap-$ov-$per-dt$dt-sm$sm-round$round" 4 $U "${S[@]}" \
              --set particles.count=$((4 * per)) --set time.dt=$dt --set migration.overlap=$ov
          done
        done
      done
    done
  done
  mps_stop
fi
fi
if want kernels; then
# The crossing step kernel by kernel (docs/BENCHMARKS.md): ncu's time of every kernel of a few
# steps on rank 0 of 2 ranks (1 x 2, time-sliced: each kernel alone on the GPU), 4.2M and 25M a
# rank, about 1 % crossing (dt = 0.0025) and none (dt = 1e-9); and one rank of each size with the
# GPU to itself, the advance-only rate of a rank with a GPU of its own.
K="$U --backend cuda --set memory.defrag=auto --set output.progress_seconds=0 --set time.steps=150"
for per in 4194304 25000000; do
  case_ "kernels-np1-$per" 1 $U --backend cuda --set memory.defrag=auto --set output.progress_seconds=0 \
    --set time.steps=1200 --set particles.count=$per --set time.dt=0.0025
  for dt in 0.0025 1e-9; do
    skip=400; [ $dt = 1e-9 ] && skip=60  # past the start; a step without crossing has one kernel
    ncu_rank0 "$OUT/kernels-np2-$per-dt$dt.csv" $skip "$B/drift" run $K --set particles.count=$((2 * per)) \
      --set time.dt=$dt
  done
done
fi
# Everything in one archive (the runner brings back a few files only).
tar -czf /tmp/drift-gpu-results.tgz -C "$OUT" . && rm -rf "${OUT:?}"/* && mv /tmp/drift-gpu-results.tgz "$OUT/"
