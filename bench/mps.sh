# CUDA MPS for the benchmark scripts (sourced): the kernels of several processes on one
# GPU run side by side instead of time-slicing. A user-level daemon; no GPU setting changes.
mps_start() {
  command -v nvidia-cuda-mps-control > /dev/null || { echo "no nvidia-cuda-mps-control on this machine"; return 1; }
  export CUDA_MPS_PIPE_DIRECTORY=/tmp/mps-pipe CUDA_MPS_LOG_DIRECTORY=/tmp/mps-log
  mkdir -p "$CUDA_MPS_PIPE_DIRECTORY" "$CUDA_MPS_LOG_DIRECTORY"
  nvidia-cuda-mps-control -d || { echo "MPS daemon did not start"; return 1; }
  sleep 1
}
mps_stop() { echo quit | nvidia-cuda-mps-control; }
