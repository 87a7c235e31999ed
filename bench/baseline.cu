// Baselines measured in the same run as drift's own figures (docs/BENCHMARKS.md):
//  plain   a plain one-thread-per-particle RK4 vortex kernel, x and y in separate
//          arrays, no owner lookup, no holes: what the particle step is compared to
//  copy    device-to-device copy bandwidth (the memory roof)
//  sort    paper Fig. 5 redone: sorting 4,194,304 32-bit keys on the GPU (with the
//          PCIe copies) against std::sort on one CPU core
// Output: one JSON object per line.
#include <cuda_runtime.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include <thrust/device_vector.h>
#include <thrust/sort.h>

#include "drift/macros.hpp"

namespace {

// The CUDA math library's sincospi, as a plain kernel calls it (drift has its own).
__device__ inline void library_sincospi(double x, double* s, double* c) { ::sincospi(x, s, c); }
__device__ inline void library_sincospi(float x, float* s, float* c) { ::sincospif(x, s, c); }

/// The vortex (paper eqs. 23-24, T = 8) at (x, y, t), evaluated in full.
template <class Real>
__device__ drift::Vec2<Real> plain_vortex(Real x, Real y, Real t) {
  Real st, ct, sx, cx, sy, cy;
  library_sincospi(t * Real(1.0 / 8), &st, &ct);
  library_sincospi(x, &sx, &cx);
  library_sincospi(y, &sy, &cy);
  const Real a = Real(2) * ct;
  return {-a * sx * sx * sy * cy, a * sx * cx * sy * sy};
}

template <class Real>
__global__ void plain_rk4(Real* x, Real* y, std::size_t n, Real t, Real dt) {
  const std::size_t i = blockIdx.x * std::size_t(blockDim.x) + threadIdx.x;
  if (i >= n) return;
  // Classical RK4 with the field evaluated at (x, y, t) per stage, as a plain kernel does.
  const Real px = x[i], py = y[i], h = dt * Real(0.5);
  const drift::Vec2<Real> k1 = plain_vortex(px, py, t);
  const drift::Vec2<Real> k2 = plain_vortex(px + h * k1.x, py + h * k1.y, t + h);
  const drift::Vec2<Real> k3 = plain_vortex(px + h * k2.x, py + h * k2.y, t + h);
  const drift::Vec2<Real> k4 = plain_vortex(px + dt * k3.x, py + dt * k3.y, t + dt);
  const Real s = dt / Real(6);
  x[i] = px + s * (k1.x + Real(2) * (k2.x + k3.x) + k4.x);
  y[i] = py + s * (k1.y + Real(2) * (k2.y + k3.y) + k4.y);
}

__global__ void init(double* x, double* y, std::size_t n) {
  const std::size_t i = blockIdx.x * std::size_t(blockDim.x) + threadIdx.x;
  if (i < n) {
    x[i] = 0.25 + 0.5 * double(i % 9973) / 9973.0;
    y[i] = 0.25 + 0.5 * double(i % 7919) / 7919.0;
  }
}

template <class Real>
__global__ void to_real(const double* in, Real* out, std::size_t n) {
  const std::size_t i = blockIdx.x * std::size_t(blockDim.x) + threadIdx.x;
  if (i < n) out[i] = Real(in[i]);
}

template <class Real>
void bench_plain(std::size_t n, int steps) {
  double *x0, *y0;
  Real *x, *y;
  cudaMalloc(&x0, n * sizeof(double));
  cudaMalloc(&y0, n * sizeof(double));
  cudaMalloc(&x, n * sizeof(Real));
  cudaMalloc(&y, n * sizeof(Real));
  const int b = 256;
  const unsigned g = unsigned((n + b - 1) / b);
  init<<<g, b>>>(x0, y0, n);
  to_real<<<g, b>>>(x0, x, n);
  to_real<<<g, b>>>(y0, y, n);
  plain_rk4<<<g, b>>>(x, y, n, Real(0), Real(0.01));  // warm-up
  cudaEvent_t a, e;
  cudaEventCreate(&a);
  cudaEventCreate(&e);
  cudaEventRecord(a);
  for (int s = 0; s < steps; ++s) plain_rk4<<<g, b>>>(x, y, n, Real(0.01 * s), Real(0.01));
  cudaEventRecord(e);
  cudaEventSynchronize(e);
  float ms = 0;
  cudaEventElapsedTime(&ms, a, e);
  const double per = ms * 1e-3 / steps;
  std::printf(
      "{\"bench\":\"plain_rk4_vortex\",\"precision\":\"%s\",\"n\":%zu,\"steps\":%d,\"seconds_per_step\":%.6e,"
      "\"particle_steps_per_second\":%.4e}\n",
      sizeof(Real) == 8 ? "float64" : "float32", n, steps, per, double(n) / per);
  cudaFree(x0);
  cudaFree(y0);
  cudaFree(x);
  cudaFree(y);
}

void bench_copy(std::size_t bytes) {
  void *a, *b;
  cudaMalloc(&a, bytes);
  cudaMalloc(&b, bytes);
  cudaMemcpy(b, a, bytes, cudaMemcpyDeviceToDevice);
  cudaEvent_t s, e;
  cudaEventCreate(&s);
  cudaEventCreate(&e);
  cudaEventRecord(s);
  for (int k = 0; k < 10; ++k) cudaMemcpy(b, a, bytes, cudaMemcpyDeviceToDevice);
  cudaEventRecord(e);
  cudaEventSynchronize(e);
  float ms = 0;
  cudaEventElapsedTime(&ms, s, e);
  std::printf("{\"bench\":\"d2d_copy\",\"bytes\":%zu,\"bandwidth_bytes_per_second\":%.4e}\n", bytes,
              2.0 * double(bytes) * 10 / (ms * 1e-3));
  cudaFree(a);
  cudaFree(b);
}

void bench_sort(std::size_t n) {
  std::mt19937 rng(1);
  std::vector<int> keys(n);
  for (auto& k : keys) k = int(rng() % 65);  // subdomain ids and the hole flag
  std::vector<int> host = keys;
  auto t0 = std::chrono::steady_clock::now();
  std::sort(host.begin(), host.end());
  const double cpu = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  thrust::device_vector<int> d(n);
  thrust::copy(keys.begin(), keys.end(), d.begin());
  thrust::sort(d.begin(), d.end());  // warm-up
  cudaDeviceSynchronize();
  t0 = std::chrono::steady_clock::now();
  thrust::copy(keys.begin(), keys.end(), d.begin());
  thrust::sort(d.begin(), d.end());
  thrust::copy(d.begin(), d.end(), host.begin());
  const double gpu_pcie = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  thrust::copy(keys.begin(), keys.end(), d.begin());
  cudaDeviceSynchronize();
  t0 = std::chrono::steady_clock::now();
  thrust::sort(d.begin(), d.end());
  cudaDeviceSynchronize();
  const double gpu = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf(
      "{\"bench\":\"sort_4M_keys\",\"n\":%zu,\"cpu_std_sort_seconds\":%.6e,\"gpu_thrust_sort_seconds\":%.6e,"
      "\"gpu_with_pcie_seconds\":%.6e}\n",
      n, cpu, gpu, gpu_pcie);
}

}  // namespace

int main(int argc, char** argv) {
  const std::size_t n = argc > 1 ? std::strtoull(argv[1], nullptr, 10) : 100000000ull;
  const int steps = argc > 2 ? std::atoi(argv[2]) : 20;
  cudaDeviceProp prop{};
  cudaGetDeviceProperties(&prop, 0);
  std::printf("{\"bench\":\"device\",\"name\":\"%s\",\"sms\":%d}\n", prop.name, prop.multiProcessorCount);
  bench_copy(std::size_t(1) << 30);
  bench_plain<double>(n, steps);
  bench_plain<float>(n, steps);
  bench_sort(4194304);
  return 0;
}
