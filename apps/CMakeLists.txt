add_executable(drift drift/main.cpp drift/progress.cpp drift/bench.cpp drift/plan.cpp)
target_link_libraries(drift PRIVATE drift::core CLI11::CLI11 nlohmann_json::nlohmann_json drift_warnings)
target_compile_definitions(drift PRIVATE DRIFT_VERSION="${PROJECT_VERSION}")
