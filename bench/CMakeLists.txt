# GPU baselines for docs/BENCHMARKS.md (built with the CUDA backend only).
add_executable(drift-baseline baseline.cu)
target_include_directories(drift-baseline PRIVATE ${PROJECT_SOURCE_DIR}/core/include)
target_link_libraries(drift-baseline PRIVATE CUDA::cudart_static)
target_compile_options(drift-baseline PRIVATE --expt-relaxed-constexpr)
