add_library(drift_core STATIC
  src/agree.cpp
  src/balance.cpp
  src/defrag.cpp
  src/engine.cpp
  src/frame.cpp
  src/omp_engine.cpp
  src/output.cpp
  src/program.cpp
  src/scene.cpp
  src/slice_grid.cpp
  src/timers.cpp)
add_library(drift::core ALIAS drift_core)

target_include_directories(drift_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(drift_core SYSTEM PUBLIC ${DRIFT_CCCL_INCLUDE})
target_compile_definitions(drift_core
  PUBLIC
    # Host-compiled files use Thrust's OpenMP system; the code names its systems
    # explicitly (thrust::omp / thrust::cuda), so this only keeps CUDA headers out of g++.
    $<$<COMPILE_LANGUAGE:CXX>:THRUST_DEVICE_SYSTEM=THRUST_DEVICE_SYSTEM_OMP>
    OMPI_SKIP_MPICXX=1
  PRIVATE DRIFT_VERSION="${PROJECT_VERSION}")
target_link_libraries(drift_core
  PUBLIC MPI::MPI_C OpenMP::OpenMP_CXX
  PRIVATE nlohmann_json::nlohmann_json drift_warnings)
# toml++ header-only: its include directory, without Debian's compiled library.
get_target_property(_toml_inc tomlplusplus::tomlplusplus INTERFACE_INCLUDE_DIRECTORIES)
target_include_directories(drift_core SYSTEM PRIVATE ${_toml_inc})

# Checkpoints and H5Part snapshots: parallel HDF5 (Debian: libhdf5-openmpi-dev).
if(DRIFT_HAVE_HDF5)
  target_sources(drift_core PRIVATE src/checkpoint.cpp src/snapshot.cpp src/hdf5_file.cpp)
  target_compile_definitions(drift_core PUBLIC DRIFT_HAVE_HDF5)
  target_include_directories(drift_core SYSTEM PRIVATE ${HDF5_C_INCLUDE_DIRS})
  target_link_libraries(drift_core PRIVATE ${HDF5_C_LIBRARIES})
else()
  target_sources(drift_core PRIVATE src/no_hdf5.cpp)
endif()

if(DRIFT_HAVE_CUDA)
  target_sources(drift_core PRIVATE src/cuda_engine.cu)
  target_compile_definitions(drift_core PUBLIC DRIFT_HAVE_CUDA)
  target_link_libraries(drift_core PUBLIC CUDA::cudart_static)
  set_target_properties(drift_core PROPERTIES CUDA_SEPARABLE_COMPILATION OFF)
  target_compile_options(drift_core PRIVATE
    $<$<COMPILE_LANGUAGE:CUDA>:--expt-relaxed-constexpr -Xcudafe --diag_suppress=20012>)
endif()
