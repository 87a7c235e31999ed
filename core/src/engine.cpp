// Backend selection and the engine factory.
#include "drift/engine.hpp"

#if __has_include(<mpi-ext.h>)
#include <mpi-ext.h>
#endif

#include "drift/detail/benchmarks.hpp"
#include "drift/detail/engine_setup.hpp"
#include "drift/detail/field_source.hpp"
#include "drift/error.hpp"
#include "drift/grid.hpp"

namespace drift {

std::vector<HistogramTiming> omp_histogram_bench(std::size_t n, int cells, int reps);
double omp_copy_bandwidth(std::size_t bytes, int reps);
template <class Real>
void omp_sincospi(const std::vector<Real>& x, std::vector<Real>* s, std::vector<Real>* c, Sincospi kind);
std::vector<std::uint64_t> omp_transform_select(std::size_t n, std::uint32_t every, int owners, std::size_t cap,
                                                std::size_t* selected);
std::vector<std::uint64_t> omp_sort_keys(const std::vector<std::uint64_t>& keys, int begin_bit, int end_bit);
#ifdef DRIFT_HAVE_CUDA
std::vector<HistogramTiming> cuda_histogram_bench(std::size_t n, int cells, int reps);
double cuda_copy_bandwidth(std::size_t bytes, int reps);
template <class Real>
void cuda_sincospi(const std::vector<Real>& x, std::vector<Real>* s, std::vector<Real>* c, Sincospi kind);
std::vector<std::uint64_t> cuda_transform_select(std::size_t n, std::uint32_t every, int owners, std::size_t cap,
                                                 std::size_t* selected);
std::vector<std::uint64_t> cuda_sort_keys(const std::vector<std::uint64_t>& keys, int begin_bit, int end_bit);
#endif

std::unique_ptr<Engine> make_omp_engine(const Scene& scene, MPI_Comm comm, const EngineState* restart,
                                        const InitialParticles* given, const detail::BuiltinFieldSource& source);
#ifdef DRIFT_HAVE_CUDA
std::unique_ptr<Engine> make_cuda_engine(const Scene& scene, MPI_Comm comm, bool gpu_aware,
                                         const EngineState* restart, const InitialParticles* given,
                                         const detail::BuiltinFieldSource& source);
#endif

bool cuda_backend_built() {
#ifdef DRIFT_HAVE_CUDA
  return true;
#else
  return false;
#endif
}

#ifndef DRIFT_HAVE_CUDA
int cuda_device_count() {
  return 0;
}
std::string cuda_device_name(int) {
  return "";
}
#endif

#ifndef DRIFT_HAVE_CUDA
namespace {
[[noreturn]] void no_cuda_backend() {
  throw Error(
      "backend 'cuda' requested, but this build of drift has no CUDA backend "
      "(configure where nvcc is found, or use --backend omp)");
}
}  // namespace
#endif

const char* to_string(BackendKind b) {
  return b == BackendKind::cuda ? "cuda" : b == BackendKind::omp ? "omp" : "auto";
}

BackendKind parse_backend_kind(const std::string& name) {
  return name == "cuda" ? BackendKind::cuda : name == "omp" ? BackendKind::omp : BackendKind::automatic;
}

BackendKind resolve_backend(BackendKind requested) {
  if (requested != BackendKind::automatic) return requested;
  return cuda_backend_built() && cuda_device_count() > 0 ? BackendKind::cuda : BackendKind::omp;
}

namespace {
/// Whether the MPI library says it can take device pointers (Open MPI's extension).
bool mpi_reports_cuda_support() {
#if defined(MPIX_CUDA_AWARE_SUPPORT) && MPIX_CUDA_AWARE_SUPPORT
  return MPIX_Query_cuda_support() == 1;
#else
  return false;
#endif
}
}  // namespace

namespace detail {

bool gpu_aware_mpi(const Scene& scene) {
  return scene.gpu_aware == GpuAwareMpi::on || (scene.gpu_aware == GpuAwareMpi::auto_ && mpi_reports_cuda_support());
}

Scene prepare_engine(const Scene& scene, MPI_Comm comm, const EngineSetup& setup, bool user_field) {
  Scene s = validate_scene(scene);
  if (user_field) {
    s.field_type = kUserFieldType;
  } else if (s.field_type == kUserFieldType) {
    throw Error(
        "field.type = \"user\" is a field given in code: pass it to drift::make_engine(scene, field, comm) "
        "(drift/user_field.hpp)");
  }
  if (setup.restart)
    check_restart_particles(s, setup.restart->particles, comm,
                            (s.removes() || !s.releases.empty()) && !setup.restart->load.empty()
                                ? setup.restart->load.back().alive
                                : -1);
  else if (setup.particles)
    check_initial_particles(s, *setup.particles, comm);
  return s;
}

void check_host_backend(const Scene& scene) {
  if (scene.gpu_aware == GpuAwareMpi::on)
    throw Error("migration.gpu_aware = \"on\" needs the CUDA backend (device buffers to hand to MPI)", 2);
}

}  // namespace detail

std::unique_ptr<Engine> make_engine(const Scene& scene, MPI_Comm comm, const EngineSetup& setup) {
  const Scene s = detail::prepare_engine(scene, comm, setup, false);
  if (s.field_type == kGridFieldType) return make_engine(s, detail::read_scene_grid_on_every_rank(s, comm), comm, setup);
  const detail::BuiltinFieldSource source{s.field_type, s.field};
  switch (resolve_backend(setup.backend)) {
    case BackendKind::cuda: {
#ifdef DRIFT_HAVE_CUDA
      return make_cuda_engine(s, comm, detail::gpu_aware_mpi(s), setup.restart, setup.particles, source);
#else
      no_cuda_backend();
#endif
    }
    default:
      detail::check_host_backend(s);
      return make_omp_engine(s, comm, setup.restart, setup.particles, source);
  }
}

std::unique_ptr<Engine> make_engine(const Scene& scene, BackendKind backend, MPI_Comm comm,
                                    const EngineState* restart) {
  EngineSetup setup;
  setup.backend = backend;
  setup.restart = restart;
  return make_engine(scene, comm, setup);
}

std::vector<HistogramTiming> benchmark_histogram(BackendKind backend, std::size_t n, int cells, int reps) {
  if (cells < 1) throw Error("histogram benchmark: cells must be >= 1", 2);
  if (resolve_backend(backend) == BackendKind::cuda) {
#ifdef DRIFT_HAVE_CUDA
    return cuda_histogram_bench(n, cells, reps);
#else
    no_cuda_backend();
#endif
  }
  return omp_histogram_bench(n, cells, reps);
}

double benchmark_copy_bandwidth(BackendKind backend, std::size_t bytes, int reps) {
  if (resolve_backend(backend) == BackendKind::cuda) {
#ifdef DRIFT_HAVE_CUDA
    return cuda_copy_bandwidth(bytes, reps);
#else
    no_cuda_backend();
#endif
  }
  return omp_copy_bandwidth(bytes, reps);
}

template <class Real>
void backend_sincospi(BackendKind backend, const std::vector<Real>& x, std::vector<Real>* s,
                      std::vector<Real>* c, Sincospi kind) {
  if (resolve_backend(backend) == BackendKind::cuda) {
#ifdef DRIFT_HAVE_CUDA
    return cuda_sincospi(x, s, c, kind);
#else
    no_cuda_backend();
#endif
  }
  omp_sincospi(x, s, c, kind);
}
template void backend_sincospi(BackendKind, const std::vector<double>&, std::vector<double>*,
                               std::vector<double>*, Sincospi);
template void backend_sincospi(BackendKind, const std::vector<float>&, std::vector<float>*,
                               std::vector<float>*, Sincospi);

std::vector<std::uint64_t> backend_transform_select(BackendKind backend, std::size_t n, std::uint32_t every,
                                                    int owners, std::size_t cap, std::size_t* selected) {
  if (every == 0 || owners < 1) throw Error("transform_select probe: every and owners must be >= 1", 2);
  if (resolve_backend(backend) == BackendKind::cuda) {
#ifdef DRIFT_HAVE_CUDA
    return cuda_transform_select(n, every, owners, cap, selected);
#else
    no_cuda_backend();
#endif
  }
  return omp_transform_select(n, every, owners, cap, selected);
}

std::vector<std::uint64_t> backend_sort_keys(BackendKind backend, const std::vector<std::uint64_t>& keys,
                                             int begin_bit, int end_bit) {
  if (begin_bit < 0 || end_bit > 64 || begin_bit > end_bit)
    throw Error("sort_keys probe: bits must satisfy 0 <= begin_bit <= end_bit <= 64", 2);
  if (resolve_backend(backend) == BackendKind::cuda) {
#ifdef DRIFT_HAVE_CUDA
    return cuda_sort_keys(keys, begin_bit, end_bit);
#else
    no_cuda_backend();
#endif
  }
  return omp_sort_keys(keys, begin_bit, end_bit);
}

}  // namespace drift
