#!/usr/bin/env bash
# The examples, as a user builds them: drift installed into a temporary prefix, each
# example configured and built against it out of tree, run on 1 and 3 ranks, and its
# results checked (check_examples; the same final.csv bytes on 1 and 3 ranks).
#   examples.sh BUILD_DIR SOURCE_DIR MPIEXEC CHECKER
set -euo pipefail
build=$1 src=$2 mpiexec=$3 check=$4
work=$(mktemp -d "${TMPDIR:-/tmp}/drift-examples-XXXXXX")
trap 'rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/prefix" >/dev/null
test -f "$work/prefix/lib/cmake/drift/driftConfig.cmake"
test -f "$work/prefix/lib/cmake/drift/driftConfigVersion.cmake"
gen=()
command -v ninja >/dev/null && gen=(-G Ninja)
# The version file: 0.2 is found, 0.1 and 1.0 are not (minor versions may change the API).
mkdir -p "$work/version"
cat > "$work/version/CMakeLists.txt" <<'CM'
cmake_minimum_required(VERSION 3.25)
project(version_check LANGUAGES C CXX)
find_package(drift 0.2 REQUIRED)
foreach(v 0.1 1.0)
  find_package(drift ${v} EXACT QUIET)
  find_package(drift ${v} QUIET)
  if(drift_FOUND)
    message(FATAL_ERROR "find_package(drift ${v}) accepted drift ${drift_VERSION}")
  endif()
endforeach()
message(STATUS "version check: drift 0.2 found, 0.1 and 1.0 refused")
CM
cmake -S "$work/version" -B "$work/version/build" "${gen[@]}" -DCMAKE_PREFIX_PATH="$work/prefix" | grep "version check"
# As a subproject: the parent's build type and targets stay its own, no program or tests.
mkdir -p "$work/parent"
cat > "$work/parent/CMakeLists.txt" <<CM
cmake_minimum_required(VERSION 3.25)
project(parent LANGUAGES C CXX)
add_subdirectory("$src" drift)
if(TARGET drift OR TARGET test_units OR NOT TARGET drift::core)
  message(FATAL_ERROR "add_subdirectory(drift) built the program or the tests, or no drift::core")
endif()
if(CMAKE_BUILD_TYPE)
  message(FATAL_ERROR "add_subdirectory(drift) set the parent's build type to \${CMAKE_BUILD_TYPE}")
endif()
message(STATUS "subproject check: drift::core only, the parent's build type untouched")
CM
cmake -S "$work/parent" -B "$work/parent/build" "${gen[@]}" | grep "subproject check"
for ex in double_gyre csv_particles coupling; do
  echo "== $ex: configure and build against $work/prefix"
  cmake -S "$src/examples/$ex" -B "$work/$ex" "${gen[@]}" -DCMAKE_BUILD_TYPE=Release \
        -DCMAKE_PREFIX_PATH="$work/prefix" >"$work/$ex.configure.log" || { cat "$work/$ex.configure.log"; exit 1; }
  cmake --build "$work/$ex" >"$work/$ex.build.log" 2>&1 || { cat "$work/$ex.build.log"; exit 1; }
done
run() {  # run NP EXAMPLE ARGS...
  local np=$1 ex=$2
  shift 2
  "$mpiexec" -np "$np" "$work/$ex/$ex" "$@"
}
for np in 1 3; do
  run $np double_gyre "$work/gyre-$np" 2000
  "$check" gyre "$work/gyre-$np/initial.csv" "$work/gyre-$np/final.csv" 1 2000
  run $np csv_particles "$src/examples/csv_particles/particles.csv" "$work/csv-$np"
  "$check" ids "$src/examples/csv_particles/particles.csv" "$work/csv-$np/final.csv"
  run $np coupling "$work/coupling-$np"
  test "$(tail -n +2 "$work/coupling-$np/final.csv" | wc -l)" -eq 4000
done
for ex in gyre csv coupling; do
  cmp "$work/$ex-1/final.csv" "$work/$ex-3/final.csv"
  echo "$ex: final.csv the same on 1 and 3 ranks"
done
if [ -f "$work/gyre-1/particles.h5part" ] || [ -f "$work/csv-1/particles.h5part" ]; then
  # The H5Part file of the CSV example: five snapshots of all 800 particles.
  if command -v h5dump >/dev/null; then
    for k in 0 4; do
      h5dump -H -d "/Step#$k/id" "$work/csv-3/particles.h5part" | grep -q "( 800 )"
    done
    echo "csv_particles: particles.h5part holds the 800 particles at the first and last snapshot"
  fi
fi
if ls "$work/gyre-1/frames/"*.png >/dev/null 2>&1; then
  echo "double_gyre: $(ls "$work/gyre-1/frames/"*.png | wc -l) frames"
fi
echo "examples: all passed"
