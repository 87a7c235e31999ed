add_library(drift_core STATIC
  src/agree.cpp
  src/attributes.cpp
  src/balance.cpp
  src/compensation.cpp
  src/defrag.cpp
  src/engine.cpp
  src/frame.cpp
  src/grid_engine.cpp
  src/grid_omp_engine.cpp
  src/grid_file.cpp
  src/grid_series.cpp
  src/initial_particles.cpp
  src/omp_engine.cpp
  src/output.cpp
  src/program.cpp
  src/release.cpp
  src/run_directory.cpp
  src/scene.cpp
  src/scene_keys.cpp
  src/scene_tables.cpp
  src/slice_grid.cpp
  src/timers.cpp
  src/version.cpp
  src/vti.cpp)
add_library(drift::core ALIAS drift_core)
set_target_properties(drift_core PROPERTIES EXPORT_NAME core POSITION_INDEPENDENT_CODE ON)

# drift/version.hpp, generated from the project's version.
configure_file(include/drift/version.hpp.in ${PROJECT_BINARY_DIR}/include/drift/version.hpp @ONLY)

target_include_directories(drift_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(drift_core SYSTEM PUBLIC ${DRIFT_CCCL_INCLUDE})
target_compile_definitions(drift_core
  PUBLIC
    # Host-compiled files use Thrust's OpenMP system; the code names its systems
    # explicitly (thrust::omp / thrust::cuda), so this only keeps CUDA headers out of g++.
    $<$<COMPILE_LANGUAGE:CXX>:THRUST_DEVICE_SYSTEM=THRUST_DEVICE_SYSTEM_OMP>
    OMPI_SKIP_MPICXX=1)
target_compile_features(drift_core PUBLIC cxx_std_17)
target_link_libraries(drift_core
  PUBLIC MPI::MPI_C OpenMP::OpenMP_CXX drift_host_flags
  PRIVATE $<BUILD_INTERFACE:nlohmann_json::nlohmann_json> $<BUILD_INTERFACE:drift_warnings>
          pugixml::static ZLIB::ZLIB)
# toml++ header-only: its include directory, without Debian's compiled library.
get_target_property(_toml_inc tomlplusplus::tomlplusplus INTERFACE_INCLUDE_DIRECTORIES)
target_include_directories(drift_core SYSTEM PRIVATE ${_toml_inc})

# Checkpoints and H5Part snapshots: parallel HDF5 (Debian: libhdf5-openmpi-dev).
if(DRIFT_HAVE_HDF5)
  target_sources(drift_core PRIVATE src/checkpoint.cpp src/snapshot.cpp src/hdf5_file.cpp src/vtkhdf.cpp)
  target_compile_definitions(drift_core PUBLIC DRIFT_HAVE_HDF5)
  target_link_libraries(drift_core PRIVATE hdf5::hdf5)
else()
  target_sources(drift_core PRIVATE src/no_hdf5.cpp)
endif()

if(DRIFT_HAVE_CUDA)
  target_sources(drift_core PRIVATE src/cuda_engine.cu src/grid_cuda_engine.cu)
  target_compile_definitions(drift_core PUBLIC DRIFT_HAVE_CUDA)
  target_link_libraries(drift_core PUBLIC CUDA::cudart_static)
  set_target_properties(drift_core PROPERTIES CUDA_SEPARABLE_COMPILATION OFF)
  # The engine's headers need these in every CUDA file that includes them (a user's too).
  target_compile_options(drift_core PUBLIC
    $<$<COMPILE_LANGUAGE:CUDA>:--expt-relaxed-constexpr -Xcudafe --diag_suppress=20012>)
endif()
