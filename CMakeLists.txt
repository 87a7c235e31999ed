cmake_minimum_required(VERSION 3.25)
project(drift VERSION 0.2.0 DESCRIPTION "Passive tracer particles on GPU clusters" LANGUAGES C CXX)

# As a subproject (add_subdirectory) drift builds its libraries only, and leaves the
# parent's build type and output directories alone.
option(DRIFT_ENABLE_CUDA "Build the CUDA backend when nvcc is found" ON)
option(DRIFT_ENABLE_HDF5 "Checkpoints and snapshots with parallel HDF5 when it is found" ON)
option(DRIFT_BUILD_APPS "Build the drift command-line program" ${PROJECT_IS_TOP_LEVEL})
option(DRIFT_BUILD_TESTS "Build the test suite" ${PROJECT_IS_TOP_LEVEL})
option(DRIFT_WERROR "Treat compiler warnings as errors" OFF)
if(DRIFT_BUILD_TESTS AND NOT DRIFT_BUILD_APPS)
  message(FATAL_ERROR "drift: DRIFT_BUILD_TESTS needs DRIFT_BUILD_APPS (the tests run the drift program)")
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(PROJECT_IS_TOP_LEVEL)
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
  set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
endif()
include(GNUInstallDirs)

find_package(MPI REQUIRED COMPONENTS C)   # the C API only: no libmpi_cxx at run time
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(tomlplusplus REQUIRED)   # used header-only (TOML_HEADER_ONLY)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(pugixml REQUIRED)   # VTK XML (.vti, .pvd) grids; linked statically
find_package(ZLIB REQUIRED)      # zlib-compressed VTK data

# Thrust: the CUDA toolkit's CCCL when the toolkit is there; without it, Debian's Thrust
# headers (libthrust-dev), which the OpenMP backend needs alone.
if(NOT DEFINED CMAKE_CUDA_COMPILER AND NOT DEFINED ENV{CUDACXX} AND EXISTS /usr/local/cuda/bin/nvcc)
  set(CMAKE_CUDA_COMPILER /usr/local/cuda/bin/nvcc CACHE FILEPATH "CUDA compiler")
endif()
find_package(CUDAToolkit QUIET)
if(CUDAToolkit_FOUND AND EXISTS "${CUDAToolkit_INCLUDE_DIRS}/cccl/thrust")
  set(_cccl "${CUDAToolkit_INCLUDE_DIRS}/cccl")
elseif(CUDAToolkit_FOUND AND EXISTS "${CUDAToolkit_INCLUDE_DIRS}/thrust")
  set(_cccl "${CUDAToolkit_INCLUDE_DIRS}")
else()
  find_path(_cccl thrust/version.h PATHS /usr/include /usr/local/include NO_CACHE)
  if(NOT _cccl)
    message(FATAL_ERROR "drift: no Thrust headers: install Debian's libthrust-dev (or the CUDA toolkit)")
  endif()
endif()
set(DRIFT_CCCL_INCLUDE "${_cccl}" CACHE PATH "The Thrust headers the OpenMP backend compiles with")
message(STATUS "drift: Thrust headers from ${DRIFT_CCCL_INCLUDE}")

set(DRIFT_HAVE_CUDA OFF)
if(DRIFT_ENABLE_CUDA AND CUDAToolkit_FOUND)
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
#
# These flags are the interface of drift::core (drift_host_flags): a user's translation unit
# that instantiates the engine for its own field (drift/user_field.hpp) compiles with them
# too, so that its particles round as the built-in fields' do. In CUDA files they go to the
# host compiler.
set(DRIFT_HOST_ARCH "native" CACHE STRING "Host CPU to compile for (-march value; empty: the compiler's default)")
set(_host_flags -ffp-contract=off -fno-trapping-math)
if(DRIFT_HOST_ARCH)
  list(APPEND _host_flags -march=${DRIFT_HOST_ARCH})
endif()
# AVX-512 CPUs: the full width (GCC prefers half of it by default); 1.6x on the vortex on a
# Xeon with AVX-512 (docs/BENCHMARKS.md). Harmless on CPUs without it.
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag(-mprefer-vector-width=512 DRIFT_HAS_VECTOR_WIDTH_FLAG)
if(DRIFT_HAS_VECTOR_WIDTH_FLAG)
  list(APPEND _host_flags -mprefer-vector-width=512)
endif()
# CUDA files that hold the OpenMP backend too (a user's field compiled as CUDA) need the
# host compiler's OpenMP flag, which OpenMP::OpenMP_CXX gives C++ files only.
set(_host_flags_cuda ${_host_flags} ${OpenMP_CXX_FLAGS})
list(JOIN _host_flags_cuda "," _host_flags_cuda)
add_library(drift_host_flags INTERFACE)
target_compile_options(drift_host_flags INTERFACE
  "$<$<COMPILE_LANGUAGE:CXX>:${_host_flags}>"
  "$<$<COMPILE_LANGUAGE:CUDA>:-Xcompiler=${_host_flags_cuda}>")
set_target_properties(drift_host_flags PROPERTIES EXPORT_NAME host_flags)
message(STATUS "drift: host code for -march=${DRIFT_HOST_ARCH}")

add_library(drift_warnings INTERFACE)
target_compile_options(drift_warnings INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic $<$<BOOL:${DRIFT_WERROR}>:-Werror>>)

add_subdirectory(core)
add_subdirectory(viz)
if(DRIFT_BUILD_APPS)
  add_subdirectory(apps)
  if(DRIFT_HAVE_CUDA)
    add_subdirectory(bench)
  endif()
endif()

include(cmake/install.cmake)

if(DRIFT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
