#!/usr/bin/env bash
# Installs what drift needs on Debian 12 (idempotent, non-interactive),
# configures and builds it, and runs the default scene (the paper's vortex) on
# 4 MPI ranks. The CUDA 13 toolkit is expected at /usr/local/cuda (its CCCL
# headers are needed even for the CPU backend; nvcc builds the GPU backend).
#   scripts/setup.sh [--no-run] [build-dir]     (default build dir: build)
set -euo pipefail
cd "$(dirname "$0")/.."
run=1
if [ "${1:-}" = "--no-run" ]; then run=0; shift; fi
build=${1:-build}

packages=(build-essential cmake ninja-build pkg-config
          libopenmpi-dev openmpi-bin
          libtomlplusplus-dev libcli11-dev nlohmann-json3-dev libgtest-dev
          libhdf5-openmpi-dev hdf5-tools
          libvtk9-dev xvfb xauth ffmpeg)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo env DEBIAN_FRONTEND=noninteractive apt-get update -qq
  $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
if [ ! -x /usr/local/cuda/bin/nvcc ] && ! command -v nvcc >/dev/null; then
  echo "setup: the CUDA toolkit (13.x) is required for its Thrust/CUB headers; install it at /usr/local/cuda" >&2
  exit 1
fi

cmake -S . -B "$build" -G Ninja ${DRIFT_CMAKE_ARGS:-}
cmake --build "$build" --parallel "$(nproc)"

if ((run)); then
  # --oversubscribe: 4 ranks also on a 2-core machine; root needs Open MPI's consent.
  flags=(--oversubscribe)
  [ "$(id -u)" -ne 0 ] || flags+=(--allow-run-as-root)
  mpirun "${flags[@]}" -np 4 "$build/bin/drift" run data/scenes/vortex.toml \
    --set output.initial_csv=initial.csv --set output.final_csv=final.csv
fi
