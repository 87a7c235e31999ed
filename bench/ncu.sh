# ncu for the benchmark scripts (sourced).
# ncu_rank0 OUT_CSV SKIP DRIFT_BIN ARGS...: ncu's time (gpu__time_duration.sum, ns) of 30
# kernels from the SKIP-th on rank 0 of 2 ranks running `DRIFT_BIN ARGS...` (1 x 2,
# time-sliced: each kernel alone on the GPU); rank 1 runs the same without ncu. ncu's
# errors go to /tmp/ncu.err, whose end is printed when the run fails.
ncu_rank0() {
  local out=$1 skip=$2
  shift 2
  mpirun --bind-to none -np 2 sh -c 'skip=$0
    if [ "$OMPI_COMM_WORLD_RANK" = 0 ]; then
      exec ncu --launch-skip "$skip" --launch-count 30 --metrics gpu__time_duration.sum --csv "$@" --out /tmp/ncu-run0
    else
      exec "$@" --out /tmp/ncu-run1
    fi' "$skip" "$@" > "$out" 2> /tmp/ncu.err || tail -3 /tmp/ncu.err
}
