// Grid engines on the CUDA backend (drift/grid.hpp).
#include "drift/detail/backend_cuda.cuh"
#include "drift/detail/engine_setup.hpp"
#include "drift/detail/grid_engine.hpp"

namespace drift {

std::unique_ptr<GridEngine> make_cuda_grid_engine(const Scene& s, MPI_Comm comm, bool gpu_aware,
                                                  const EngineSetup& setup, GridSeries series) {
  detail::use_rank_device(comm);
  if (s.precision == Precision::float32)
    return detail::make_grid_simulation<float, CudaBackend>(s, comm, gpu_aware, setup, std::move(series));
  return detail::make_grid_simulation<double, CudaBackend>(s, comm, gpu_aware, setup, std::move(series));
}

}  // namespace drift
