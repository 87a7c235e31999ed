// Grid engines on the OpenMP backend (drift/grid.hpp).
#include "drift/detail/backend_omp.hpp"
#include "drift/detail/engine_setup.hpp"
#include "drift/detail/grid_engine.hpp"

namespace drift {

std::unique_ptr<GridEngine> make_omp_grid_engine(const Scene& s, MPI_Comm comm, const EngineSetup& setup,
                                                 GridSeries series) {
  detail::check_host_backend(s);
  detail::share_cores_between_ranks(comm);
  if (s.precision == Precision::float32)
    return detail::make_grid_simulation<float, OmpBackend>(s, comm, false, setup, std::move(series));
  return detail::make_grid_simulation<double, OmpBackend>(s, comm, false, setup, std::move(series));
}

}  // namespace drift
