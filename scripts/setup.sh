#!/usr/bin/env bash
# Installs what drift needs on Debian 12 (idempotent, non-interactive),
# configures and builds it, and runs the default scene (the paper's vortex) on
# 4 MPI ranks: frames, a movie, the load chart and ParaView's series in out/vortex/. With the CUDA toolkit (nvcc at /usr/local/cuda or on PATH) it
# builds the GPU backend too; without it, the CPU (OpenMP) backend alone, with
# Debian's Thrust headers (libthrust-dev).
#   scripts/setup.sh [--no-run] [build-dir]     (default build dir: build)
set -euo pipefail
cd "$(dirname "$0")/.."
run=1
if [ "${1:-}" = "--no-run" ]; then run=0; shift; fi
build=${1:-build}

packages=(build-essential cmake ninja-build pkg-config
          libopenmpi-dev openmpi-bin
          libtomlplusplus-dev libcli11-dev nlohmann-json3-dev libgtest-dev
          libpugixml-dev zlib1g-dev libcsv-dev
          libhdf5-openmpi-dev hdf5-tools
          xvfb xauth ffmpeg)
# The viewer: VTK 9. Debian's python3-paraview conflicts with libvtk9-dev; where ParaView
# is installed, drift builds its viewer against ParaView's own VTK (paraview-dev) instead.
if dpkg-query -W -f='${Status}' python3-paraview 2>/dev/null | grep -q "install ok installed"; then
  echo "setup: ParaView's Python is installed (it conflicts with libvtk9-dev): using ParaView's VTK (paraview-dev)"
  packages+=(paraview-dev)
else
  packages+=(libvtk9-dev)
fi
# An nvcc that runs (a wrapper left behind by a removed toolkit does not count).
have_nvcc=0
for nvcc in /usr/local/cuda/bin/nvcc "$(command -v nvcc || true)"; do
  if [ -n "$nvcc" ] && "$nvcc" --version >/dev/null 2>&1; then have_nvcc=1; fi
done
# Thrust's headers for the OpenMP backend: the toolkit's own, or Debian's.
((have_nvcc)) || packages+=(libthrust-dev)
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
((have_nvcc)) || echo "setup: no CUDA toolkit found: building the CPU (OpenMP) backend only"

cmake -S . -B "$build" -G Ninja ${DRIFT_CMAKE_ARGS:-}
cmake --build "$build" --parallel "$(nproc)"

if ((run)); then
  # --oversubscribe: 4 ranks also on a 2-core machine; root needs Open MPI's consent.
  flags=(--oversubscribe)
  [ "$(id -u)" -ne 0 ] || flags+=(--allow-run-as-root)
  mpirun "${flags[@]}" -np 4 "$build/bin/drift" run data/scenes/vortex.toml --overwrite \
    --set output.initial_csv=initial.csv --set output.final_csv=final.csv
fi
