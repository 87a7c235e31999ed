// The CUDA backend: Thrust's CUDA system. Only nvcc-compiled files include this.
#pragma once

#include <cuda_runtime.h>

#include <cstddef>
#include <string>

#include <thrust/system/cuda/execution_policy.h>
#include <thrust/system/cuda/vector.h>

#include "drift/error.hpp"

namespace drift {

/// Throws drift::Error (exit code 3) naming the call when a CUDA runtime call fails.
inline void cuda_check(cudaError_t e, const char* what) {
  if (e != cudaSuccess) throw Error(std::string("CUDA error in ") + what + ": " + cudaGetErrorString(e), 3);
}

struct CudaBackend {
  static constexpr const char* name = "cuda";
  template <class T>
  using vector = thrust::cuda::vector<T>;
  static auto policy() { return thrust::cuda::par; }
  static constexpr bool memory_is_host = false;

  /// Pinned (page-locked) host staging buffer for MPI: one D->H and one H->D copy per exchange.
  class HostBuffer {
   public:
    HostBuffer() = default;
    HostBuffer(const HostBuffer&) = delete;
    HostBuffer& operator=(const HostBuffer&) = delete;
    ~HostBuffer() {
      if (ptr_) cudaFreeHost(ptr_);
    }
    void* reserve(std::size_t bytes) {
      if (bytes > cap_) {
        if (ptr_) cuda_check(cudaFreeHost(ptr_), "cudaFreeHost");
        ptr_ = nullptr;
        cap_ = bytes + bytes / 2;
        cuda_check(cudaMallocHost(&ptr_, cap_), "cudaMallocHost (MPI staging buffer)");
      }
      return ptr_;
    }

   private:
    void* ptr_ = nullptr;
    std::size_t cap_ = 0;
  };

  static void copy_to_host(void* dst, const void* src, std::size_t bytes) {
    if (bytes) cuda_check(cudaMemcpy(dst, src, bytes, cudaMemcpyDeviceToHost), "cudaMemcpy D->H");
  }
  static void copy_to_device(void* dst, const void* src, std::size_t bytes) {
    if (bytes) cuda_check(cudaMemcpy(dst, src, bytes, cudaMemcpyHostToDevice), "cudaMemcpy H->D");
  }
  static std::string device_name() {
    int dev = 0;
    cudaDeviceProp prop{};
    if (cudaGetDevice(&dev) != cudaSuccess || cudaGetDeviceProperties(&prop, dev) != cudaSuccess)
      return "unknown CUDA device";
    return prop.name;
  }
  static std::size_t free_memory() {
    std::size_t free = 0, total = 0;
    if (cudaMemGetInfo(&free, &total) != cudaSuccess) return 0;
    return free;
  }
};

}  // namespace drift
