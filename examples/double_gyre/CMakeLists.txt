# The double gyre as a field of your own, built against an installed drift:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=/where/drift/is && cmake --build build
#   mpirun -np 3 build/double_gyre out
cmake_minimum_required(VERSION 3.25)
project(double_gyre LANGUAGES C CXX)
find_package(drift 0.2 REQUIRED)

# One source for both backends: compiled as CUDA where drift has the CUDA backend.
if(drift_HAVE_CUDA)
  if(NOT CMAKE_CUDA_ARCHITECTURES)
    set(CMAKE_CUDA_ARCHITECTURES ${drift_CUDA_ARCHITECTURES})
  endif()
  enable_language(CUDA)
  set_source_files_properties(double_gyre.cpp PROPERTIES LANGUAGE CUDA)
endif()
add_executable(double_gyre double_gyre.cpp)
target_link_libraries(double_gyre PRIVATE drift::core)
if(drift_HAVE_VIZ)
  target_link_libraries(double_gyre PRIVATE drift::viz)  # frames
endif()
