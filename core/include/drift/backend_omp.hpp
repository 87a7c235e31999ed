// The OpenMP backend: Thrust's OMP system on host memory. Compiled by the host
// compiler; the same algorithm templates are instantiated for CudaBackend by nvcc.
#pragma once

#include <cstddef>
#include <cstring>
#include <string>
#include <vector>

#include <thrust/system/omp/execution_policy.h>
#include <thrust/system/omp/vector.h>

namespace drift {

struct OmpBackend {
  static constexpr const char* name = "omp";
  template <class T>
  using vector = thrust::omp::vector<T>;
  static auto policy() { return thrust::omp::par; }
  /// Backend memory is host memory: MPI reads it directly and staging copies are skipped.
  static constexpr bool memory_is_host = true;

  /// Host staging buffer (unused by this backend: memory_is_host).
  class HostBuffer {
   public:
    void* reserve(std::size_t bytes) {
      if (bytes > buf_.size()) buf_.resize(bytes);
      return buf_.data();
    }

   private:
    std::vector<char> buf_;
  };

  static void copy_to_host(void* dst, const void* src, std::size_t bytes) {
    if (bytes) std::memcpy(dst, src, bytes);
  }
  static void copy_to_device(void* dst, const void* src, std::size_t bytes) {
    if (bytes) std::memcpy(dst, src, bytes);
  }
  static std::string device_name();
  /// Bytes the backend could still allocate (0 = unknown).
  static std::size_t free_memory() { return 0; }
};

}  // namespace drift
