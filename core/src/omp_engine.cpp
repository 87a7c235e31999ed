// The OpenMP instantiation of the engine (host compiler).
#include <omp.h>

#include <cstdlib>
#include <fstream>

#include "drift/detail/backend_omp.hpp"
#include "drift/detail/microbenchmarks.hpp"
#include "drift/detail/engine_setup.hpp"
#include "drift/detail/simulation.hpp"

namespace drift {

std::string OmpBackend::device_name() {
  std::string model = "CPU";
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  return model + " (" + std::to_string(omp_get_max_threads()) + " OpenMP threads)";
}

namespace detail {
/// Without OMP_NUM_THREADS, ranks sharing a node split its cores instead of each taking
/// all of them (OpenMP threads spinning on oversubscribed cores slow a job by 100x).
void share_cores_between_ranks(MPI_Comm comm) {
  if (std::getenv("OMP_NUM_THREADS")) return;
  MPI_Comm node;
  MPI_Comm_split_type(comm, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &node);
  int local = 1;
  MPI_Comm_size(node, &local);
  MPI_Comm_free(&node);
  const int threads = omp_get_num_procs() / local;
  omp_set_num_threads(threads > 1 ? threads : 1);
}
}  // namespace detail

std::unique_ptr<Engine> make_omp_engine(const Scene& scene, MPI_Comm comm, const EngineState* restart,
                                        const InitialParticles* given, const detail::BuiltinFieldSource& source) {
  detail::share_cores_between_ranks(comm);
  if (scene.precision == Precision::float32)
    return std::make_unique<Simulation<float, OmpBackend>>(scene, comm, false, restart, given, source);
  return std::make_unique<Simulation<double, OmpBackend>>(scene, comm, false, restart, given, source);
}

std::vector<HistogramTiming> omp_histogram_bench(std::size_t n, int cells, int reps) {
  return histogram_bench<OmpBackend>(n, cells, reps);
}

double omp_copy_bandwidth(std::size_t bytes, int reps) {
  return copy_bandwidth_bench<OmpBackend>(bytes, reps);
}

template <class Real>
void omp_sincospi(const std::vector<Real>& x, std::vector<Real>* s, std::vector<Real>* c, Sincospi kind) {
  sincospi_on<OmpBackend>(x, s, c, kind);
}
template void omp_sincospi(const std::vector<double>&, std::vector<double>*, std::vector<double>*, Sincospi);
template void omp_sincospi(const std::vector<float>&, std::vector<float>*, std::vector<float>*, Sincospi);

std::vector<std::uint64_t> omp_transform_select(std::size_t n, std::uint32_t every, int owners, std::size_t cap,
                                                std::size_t* selected) {
  return transform_select_on<OmpBackend>(n, every, owners, cap, selected);
}

std::vector<std::uint64_t> omp_sort_keys(const std::vector<std::uint64_t>& keys, int begin_bit, int end_bit) {
  return sort_keys_on<OmpBackend>(keys, begin_bit, end_bit);
}

}  // namespace drift
