# A solver that changes the field between steps, built against an installed drift:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=/where/drift/is && cmake --build build
#   mpirun -np 3 build/coupling out
cmake_minimum_required(VERSION 3.25)
project(coupling LANGUAGES C CXX)
find_package(drift 0.2 REQUIRED)

# One source for both backends: compiled as CUDA where drift has the CUDA backend.
if(drift_HAVE_CUDA)
  if(NOT CMAKE_CUDA_ARCHITECTURES)
    set(CMAKE_CUDA_ARCHITECTURES ${drift_CUDA_ARCHITECTURES})
  endif()
  enable_language(CUDA)
  set_source_files_properties(coupling.cpp PROPERTIES LANGUAGE CUDA)
endif()
add_executable(coupling coupling.cpp)
target_link_libraries(coupling PRIVATE drift::core)
if(drift_HAVE_VIZ)
  target_link_libraries(coupling PRIVATE drift::viz)  # frames
endif()
