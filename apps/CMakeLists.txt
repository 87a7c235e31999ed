add_executable(drift drift/main.cpp drift/progress.cpp drift/bench.cpp drift/plan.cpp drift/movie.cpp drift/user_fields.cpp
  drift/field_sample.cpp drift/grid_bench.cpp drift/paraview.cpp drift/chart.cpp)
# Compiled as a user's field file is: CUDA where drift has the CUDA backend.
if(DRIFT_HAVE_CUDA)
  set_source_files_properties(drift/user_fields.cpp PROPERTIES LANGUAGE CUDA)
endif()
target_link_libraries(drift PRIVATE drift::core CLI11::CLI11 nlohmann_json::nlohmann_json drift_warnings)
if(DRIFT_HAVE_VIZ)
  target_link_libraries(drift PRIVATE drift::viz)
endif()
install(TARGETS drift RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
