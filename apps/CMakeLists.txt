add_executable(drift drift/main.cpp drift/progress.cpp)
target_link_libraries(drift PRIVATE drift::core CLI11::CLI11 drift_warnings)
target_compile_definitions(drift PRIVATE DRIFT_VERSION="${PROJECT_VERSION}")
