find_package(GTest REQUIRED)

# Ranks on a 2-core CI machine: oversubscribe, one OpenMP thread per rank, yield when idle.
# HWLOC_COMPONENTS=-gl: hwloc's GL plugin (in Open MPI's topology discovery) opens X displays
# :0, :1, ... whether or not DISPLAY is set; when a viewer test's Xvfb stops meanwhile (ctest
# -j), Xlib ends the MPI process ("X connection to :0 broken").
set(DRIFT_TEST_ENV
  OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
  OMPI_MCA_rmaps_base_oversubscribe=1 OMPI_MCA_mpi_yield_when_idle=1
  OMP_NUM_THREADS=1 HWLOC_COMPONENTS=-gl)

function(drift_test name)
  add_executable(${name} ${name}.cpp mpi_main.cpp)
  target_link_libraries(${name} PRIVATE drift::core GTest::gtest drift_warnings)
endfunction()

# add_mpi_test(<test> <executable> NP <n>...): one ctest entry per rank count.
function(add_mpi_test name exe)
  cmake_parse_arguments(A "" "" "NP" ${ARGN})
  foreach(np IN LISTS A_NP)
    add_test(NAME ${name}.np${np}
      COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} ${MPIEXEC_PREFLAGS}
              $<TARGET_FILE:${exe}> ${MPIEXEC_POSTFLAGS})
    # A deadlock fails the test instead of hanging CI.
    set_tests_properties(${name}.np${np} PROPERTIES ENVIRONMENT "${DRIFT_TEST_ENV}" TIMEOUT 600)
  endforeach()
endfunction()

drift_test(test_accuracy)
add_mpi_test(accuracy test_accuracy NP 1)

# Tests that run the drift program (DRIFT_BIN), with the build's options as macros.
function(drift_cli_test name source)
  add_executable(${source} ${source}.cpp)
  target_link_libraries(${source} PRIVATE GTest::gtest_main drift_warnings)
  target_compile_definitions(${source} PRIVATE DRIFT_BIN="$<TARGET_FILE:drift>" MPIEXEC="${MPIEXEC_EXECUTABLE}"
    DRIFT_DATA="${PROJECT_SOURCE_DIR}/data"
    $<$<BOOL:${DRIFT_HAVE_HDF5}>:DRIFT_HAVE_HDF5> $<$<BOOL:${DRIFT_HAVE_VIZ}>:DRIFT_HAVE_VIZ>)
  add_dependencies(${source} drift)
  add_test(NAME ${name} COMMAND ${source})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "${DRIFT_TEST_ENV}" TIMEOUT 600)
endfunction()
drift_cli_test(cli test_cli)
drift_cli_test(bench_cli test_bench_cli)
if(DRIFT_HAVE_HDF5)
  drift_cli_test(restart_cli test_restart_cli)
endif()
drift_cli_test(outputs_cli test_outputs_cli)
drift_cli_test(grid_cli test_grid_cli)
drift_cli_test(lifecycle_cli test_lifecycle_cli)
target_link_libraries(test_lifecycle_cli PRIVATE nlohmann_json::nlohmann_json)

drift_test(test_units)
target_compile_definitions(test_units PRIVATE DRIFT_SCENES="${PROJECT_SOURCE_DIR}/data/scenes")
add_mpi_test(units test_units NP 1)

drift_test(test_migration)
add_mpi_test(migration test_migration NP 1 2 3 4 6)

drift_test(test_lifecycle)
add_mpi_test(lifecycle test_lifecycle NP 1 3 4 6)

drift_test(test_node_copies)
add_mpi_test(node_copies test_node_copies NP 1 2 3 4 6)

drift_test(test_backends)
add_mpi_test(backends test_backends NP 1 2 3)

drift_test(test_grid)
add_mpi_test(grid test_grid NP 1 2 3)

drift_test(test_balance)
target_link_libraries(test_balance PRIVATE nlohmann_json::nlohmann_json)
add_mpi_test(balance test_balance NP 1 4 6 16)

if(DRIFT_HAVE_HDF5)
  drift_test(test_checkpoint)
  target_include_directories(test_checkpoint SYSTEM PRIVATE ${HDF5_C_INCLUDE_DIRS})
  target_link_libraries(test_checkpoint PRIVATE ${HDF5_C_LIBRARIES})
  add_mpi_test(checkpoint test_checkpoint NP 1 2 3)
  drift_test(test_grid_hdf5)
  target_include_directories(test_grid_hdf5 SYSTEM PRIVATE ${HDF5_C_INCLUDE_DIRS})
  target_link_libraries(test_grid_hdf5 PRIVATE ${HDF5_C_LIBRARIES})
  add_mpi_test(grid_hdf5 test_grid_hdf5 NP 1 2)
endif()
if(DRIFT_HAVE_HDF5)
  add_test(NAME checkpoint_sigkill
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/kill_during_checkpoint.sh $<TARGET_FILE:drift>
            ${MPIEXEC_EXECUTABLE} ${PROJECT_SOURCE_DIR}/data/scenes/vortex.toml)
  set_tests_properties(checkpoint_sigkill PROPERTIES ENVIRONMENT "${DRIFT_TEST_ENV}" TIMEOUT 600)
  # The kill-and-restart loop: 5 trials here, more with DRIFT_SOAK_TRIALS.
  add_test(NAME soak_restart
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/soak_restart.sh $<TARGET_FILE:drift>
            ${MPIEXEC_EXECUTABLE} ${PROJECT_SOURCE_DIR}/data/scenes/vortex.toml)
  set_tests_properties(soak_restart PROPERTIES ENVIRONMENT "${DRIFT_TEST_ENV}" TIMEOUT 900)
  # A disk filled by another process during checkpoints and snapshots (needs a tmpfs mount).
  add_test(NAME full_disk
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/full_disk.sh $<TARGET_FILE:drift>
            ${MPIEXEC_EXECUTABLE} ${PROJECT_SOURCE_DIR}/data/scenes/vortex.toml)
  set_tests_properties(full_disk PROPERTIES ENVIRONMENT "${DRIFT_TEST_ENV}" TIMEOUT 1200 SKIP_RETURN_CODE 77)
endif()
# drift plan's pick is within 10 % of the cheapest candidate it lists, all run in full; alone,
# since it times runs.
add_test(NAME plan_cheapest
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/plan_cheapest.sh $<TARGET_FILE:drift>
          ${PROJECT_SOURCE_DIR}/data/scenes/vortex.toml 1e-4)
set_tests_properties(plan_cheapest PROPERTIES ENVIRONMENT "${DRIFT_TEST_ENV}" TIMEOUT 600 RUN_SERIAL TRUE)
# drift plan on a gridded field (the double gyre, 1,000 particles to t = 0.5): its models
# and its pick's error against bicubic on every node at DP5 and dt/8.
add_test(NAME plan_grid
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/plan_grid.sh $<TARGET_FILE:drift>
          ${PROJECT_SOURCE_DIR}/data/scenes/gyre_grid.toml 1e-3 --set particles.count=1000 --set time.steps=100)
set_tests_properties(plan_grid PROPERTIES ENVIRONMENT "${DRIFT_TEST_ENV}" TIMEOUT 600)
# ParaView itself reads the outputs (skipped where pvbatch and its Python modules are missing).
if(DRIFT_HAVE_HDF5 AND DRIFT_HAVE_VIZ)
  set(DRIFT_PARAVIEW_PYTHONPATH "" CACHE PATH
      "ParaView's Python modules (python3-paraview unpacked), for the paraview_opens test")
  add_test(NAME paraview_opens
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/paraview_opens.sh $<TARGET_FILE:drift> ${MPIEXEC_EXECUTABLE}
            ${PROJECT_SOURCE_DIR}/data/scenes/vortex.toml ${PROJECT_SOURCE_DIR}/data
            ${CMAKE_CURRENT_SOURCE_DIR}/paraview_opens.py)
  set_tests_properties(paraview_opens PROPERTIES
    ENVIRONMENT "${DRIFT_TEST_ENV};DRIFT_PARAVIEW_PYTHONPATH=${DRIFT_PARAVIEW_PYTHONPATH}"
    TIMEOUT 600 SKIP_RETURN_CODE 77)
endif()
if(DRIFT_HAVE_VIZ)
  drift_test(test_viz)
  target_link_libraries(test_viz PRIVATE drift::viz)
  target_compile_definitions(test_viz PRIVATE DRIFT_DATA="${PROJECT_SOURCE_DIR}/data")
  add_mpi_test(viz test_viz NP 1)
  drift_test(test_grid_vtk)
  target_link_libraries(test_grid_vtk PRIVATE drift::viz)
  target_compile_definitions(test_grid_vtk PRIVATE DRIFT_DATA="${PROJECT_SOURCE_DIR}/data")
  add_mpi_test(grid_vtk test_grid_vtk NP 1)
  # VTK's HDF reader, in a program of its own (it links the serial HDF5, drift the parallel).
  find_package(VTK 9 QUIET COMPONENTS IOHDF CommonDataModel)
  if(DRIFT_HAVE_HDF5 AND TARGET VTK::IOHDF)
    add_executable(vtkhdf_dump vtkhdf_dump.cpp)
    target_link_libraries(vtkhdf_dump PRIVATE VTK::IOHDF VTK::CommonDataModel)
    target_compile_definitions(test_grid_vtk PRIVATE DRIFT_VTKHDF_DUMP="$<TARGET_FILE:vtkhdf_dump>")
    add_dependencies(test_grid_vtk vtkhdf_dump)
  endif()
  drift_test(test_pvtu)
  target_link_libraries(test_pvtu PRIVATE drift::viz)
  add_mpi_test(pvtu test_pvtu NP 1 3)
endif()

# The public door for users' fields, compiled as a user's file is: as CUDA where drift has
# the CUDA backend.
drift_test(test_user_field)
target_include_directories(test_user_field PRIVATE ${PROJECT_SOURCE_DIR}/apps/drift)
if(DRIFT_HAVE_CUDA)
  set_source_files_properties(test_user_field.cpp PROPERTIES LANGUAGE CUDA)
endif()
if(DRIFT_HAVE_HDF5)
  target_include_directories(test_user_field SYSTEM PRIVATE ${HDF5_C_INCLUDE_DIRS})
endif()
add_mpi_test(user_field test_user_field NP 1 2 3)
drift_test(test_user_attributes)
if(DRIFT_HAVE_CUDA)
  set_source_files_properties(test_user_attributes.cpp PROPERTIES LANGUAGE CUDA)
endif()
if(DRIFT_HAVE_HDF5)
  target_include_directories(test_user_attributes SYSTEM PRIVATE ${HDF5_C_INCLUDE_DIRS})
endif()
add_mpi_test(user_attributes test_user_attributes NP 1 3 4)

# The examples built against the installed package (examples/), run on 1 and 3 ranks.
add_executable(check_examples check_examples.cpp)
target_link_libraries(check_examples PRIVATE drift_warnings)
add_test(NAME examples
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/examples.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}
          ${MPIEXEC_EXECUTABLE} $<TARGET_FILE:check_examples>)
set_tests_properties(examples PROPERTIES ENVIRONMENT "${DRIFT_TEST_ENV}" TIMEOUT 1800)
