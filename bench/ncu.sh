# ncu for the benchmark scripts (sourced).
# ncu_rank0 OUT SKIP DRIFT_BIN ARGS...: ncu on rank 0 of 2 ranks running `DRIFT_BIN
# ARGS...` (1 x 2, time-sliced: each kernel alone on the GPU), from the SKIP-th kernel on;
# rank 1 runs the same without ncu. What ncu measures is NCU_OPTS, by default the time
# (gpu__time_duration.sum, ns) of 30 kernels as CSV. ncu's errors go to /tmp/ncu.err,
# whose end is printed when the run fails.
ncu_rank0() {
  local out=$1 skip=$2
  shift 2
  mpirun --bind-to none -np 2 sh -c 'skip=$0 opts=$1
    shift
    if [ "$OMPI_COMM_WORLD_RANK" = 0 ]; then
      exec ncu --launch-skip "$skip" $opts "$@" --out /tmp/ncu-run0
    else
      exec "$@" --out /tmp/ncu-run1
    fi' "$skip" "${NCU_OPTS:---launch-count 30 --metrics gpu__time_duration.sum --csv}" "$@" > "$out" 2> /tmp/ncu.err ||
    tail -3 /tmp/ncu.err
}
