// The CUDA instantiation of the engine (nvcc).
#include "drift/detail/backend_cuda.cuh"
#include "drift/detail/microbenchmarks.hpp"
#include "drift/detail/engine_setup.hpp"
#include "drift/detail/simulation.hpp"

namespace drift {

int cuda_device_count() {
  int n = 0;
  if (cudaGetDeviceCount(&n) != cudaSuccess) {
    cudaGetLastError();  // clear the sticky "no device / no driver" error
    return 0;
  }
  return n;
}

std::string cuda_device_name(int i) {
  cudaDeviceProp prop{};
  if (cudaGetDeviceProperties(&prop, i) != cudaSuccess) {
    cudaGetLastError();
    return "";
  }
  return prop.name;
}

namespace {
void require_device() {
  if (cuda_device_count() == 0) throw Error("backend 'cuda' requested, but no CUDA device is visible", 2);
}

}  // namespace

namespace detail {
void use_rank_device(MPI_Comm comm) {
  require_device();
  const int ndev = cuda_device_count();
  // One device per rank on a node, round robin: ranks sharing a node share the GPUs.
  MPI_Comm node;
  MPI_Comm_split_type(comm, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &node);
  int local = 0;
  MPI_Comm_rank(node, &local);
  MPI_Comm_free(&node);
  cuda_check(cudaSetDevice(local % ndev), "cudaSetDevice");
}
}  // namespace detail

std::unique_ptr<Engine> make_cuda_engine(const Scene& scene, MPI_Comm comm, bool gpu_aware,
                                         const EngineState* restart, const InitialParticles* given,
                                         const detail::BuiltinFieldSource& source) {
  detail::use_rank_device(comm);
  if (scene.precision == Precision::float32)
    return std::make_unique<Simulation<float, CudaBackend>>(scene, comm, gpu_aware, restart, given, source);
  return std::make_unique<Simulation<double, CudaBackend>>(scene, comm, gpu_aware, restart, given, source);
}

std::vector<HistogramTiming> cuda_histogram_bench(std::size_t n, int cells, int reps) {
  require_device();
  return histogram_bench<CudaBackend>(n, cells, reps);
}

double cuda_copy_bandwidth(std::size_t bytes, int reps) {
  require_device();
  return copy_bandwidth_bench<CudaBackend>(bytes, reps);
}

template <class Real>
void cuda_sincospi(const std::vector<Real>& x, std::vector<Real>* s, std::vector<Real>* c, Sincospi kind) {
  require_device();
  sincospi_on<CudaBackend>(x, s, c, kind);
}
template void cuda_sincospi(const std::vector<double>&, std::vector<double>*, std::vector<double>*, Sincospi);
template void cuda_sincospi(const std::vector<float>&, std::vector<float>*, std::vector<float>*, Sincospi);

std::vector<std::uint64_t> cuda_transform_select(std::size_t n, std::uint32_t every, int owners, std::size_t cap,
                                                 std::size_t* selected) {
  require_device();
  return transform_select_on<CudaBackend>(n, every, owners, cap, selected);
}

std::vector<std::uint64_t> cuda_sort_keys(const std::vector<std::uint64_t>& keys, int begin_bit, int end_bit) {
  require_device();
  return sort_keys_on<CudaBackend>(keys, begin_bit, end_bit);
}

}  // namespace drift
