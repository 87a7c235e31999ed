cmake_minimum_required(VERSION 3.25)
project(drift VERSION 0.1.0 DESCRIPTION "Passive tracer particles on GPU clusters" LANGUAGES C CXX)

option(DRIFT_ENABLE_CUDA "Build the CUDA backend when nvcc is found" ON)
option(DRIFT_ENABLE_HDF5 "Checkpoints and snapshots with parallel HDF5 when it is found" ON)
option(DRIFT_BUILD_TESTS "Build the test suite" ON)
option(DRIFT_WERROR "Treat compiler warnings as errors" OFF)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

find_package(MPI REQUIRED COMPONENTS C)   # the C API only: no libmpi_cxx at run time
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(tomlplusplus REQUIRED)   # used header-only (TOML_HEADER_ONLY)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

# CCCL (Thrust, CUB) comes with the CUDA toolkit; the OpenMP backend needs only its headers.
if(NOT DEFINED CMAKE_CUDA_COMPILER AND NOT DEFINED ENV{CUDACXX} AND EXISTS /usr/local/cuda/bin/nvcc)
  set(CMAKE_CUDA_COMPILER /usr/local/cuda/bin/nvcc CACHE FILEPATH "CUDA compiler")
endif()
find_package(CUDAToolkit REQUIRED)
if(EXISTS "${CUDAToolkit_INCLUDE_DIRS}/cccl/thrust")
  set(DRIFT_CCCL_INCLUDE "${CUDAToolkit_INCLUDE_DIRS}/cccl")
else()
  set(DRIFT_CCCL_INCLUDE "${CUDAToolkit_INCLUDE_DIRS}")
endif()

set(DRIFT_HAVE_CUDA OFF)
if(DRIFT_ENABLE_CUDA)
  include(CheckLanguage)
  check_language(CUDA)
  if(CMAKE_CUDA_COMPILER)
    if(NOT DEFINED CMAKE_CUDA_ARCHITECTURES)
      set(CMAKE_CUDA_ARCHITECTURES 90)
    endif()
    enable_language(CUDA)
    set(CMAKE_CUDA_STANDARD 17)
    set(CMAKE_CUDA_STANDARD_REQUIRED ON)
    set(DRIFT_HAVE_CUDA ON)
  endif()
endif()
message(STATUS "drift: CUDA backend ${DRIFT_HAVE_CUDA} (architectures: ${CMAKE_CUDA_ARCHITECTURES})")

set(DRIFT_HAVE_HDF5 OFF)
if(DRIFT_ENABLE_HDF5)
  set(HDF5_PREFER_PARALLEL TRUE)
  find_package(HDF5 COMPONENTS C)
  if(HDF5_FOUND AND HDF5_IS_PARALLEL)
    set(DRIFT_HAVE_HDF5 ON)
  elseif(HDF5_FOUND)
    message(WARNING "drift: the HDF5 found (${HDF5_C_LIBRARIES}) is serial; checkpoints need parallel HDF5 (libhdf5-openmpi-dev)")
  endif()
endif()
message(STATUS "drift: HDF5 checkpoints and snapshots ${DRIFT_HAVE_HDF5}")

# The OpenMP backend's advance is written for the host compiler to vectorise across
# particles (OmpBackend::transform_select). DRIFT_HOST_ARCH is the CPU it is compiled for
# (-march; "native" by default: this machine's vector units; empty for the compiler's
# default, e.g. binaries that move to another machine). -ffp-contract=off keeps every host
# result the same whatever the vector width (a particle computed in a vector lane or in the
# scalar remainder of a loop rounds alike), so runs stay bitwise independent of the rank
# count; -fno-trapping-math lets the compiler evaluate both sides of a select (drift
# enables no floating-point traps).
set(DRIFT_HOST_ARCH "native" CACHE STRING "Host CPU to compile for (-march value; empty: the compiler's default)")
add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-ffp-contract=off> $<$<COMPILE_LANGUAGE:CXX>:-fno-trapping-math>)
if(DRIFT_HOST_ARCH)
  add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-march=${DRIFT_HOST_ARCH}>)
endif()
# AVX-512 CPUs: the full width (GCC prefers half of it by default); 1.6x on the vortex on a
# Xeon with AVX-512 (docs/BENCHMARKS.md). Harmless on CPUs without it.
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag(-mprefer-vector-width=512 DRIFT_HAS_VECTOR_WIDTH_FLAG)
if(DRIFT_HAS_VECTOR_WIDTH_FLAG)
  add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-mprefer-vector-width=512>)
endif()
message(STATUS "drift: host code for -march=${DRIFT_HOST_ARCH}")

add_library(drift_warnings INTERFACE)
target_compile_options(drift_warnings INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic $<$<BOOL:${DRIFT_WERROR}>:-Werror>>)

add_subdirectory(core)
add_subdirectory(viz)
add_subdirectory(apps)
if(DRIFT_HAVE_CUDA)
  add_subdirectory(bench)
endif()

if(DRIFT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
