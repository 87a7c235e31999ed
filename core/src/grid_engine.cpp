// The factory of grid engines (drift/grid.hpp): the checks of the grid against the scene,
// then the backend's engine.
#include <utility>

#include "drift/detail/agree.hpp"
#include "drift/detail/engine_setup.hpp"
#include "drift/error.hpp"
#include "drift/grid.hpp"

namespace drift {

std::unique_ptr<GridEngine> make_omp_grid_engine(const Scene& s, MPI_Comm comm, const EngineSetup& setup,
                                                 GridSeries series);
#ifdef DRIFT_HAVE_CUDA
std::unique_ptr<GridEngine> make_cuda_grid_engine(const Scene& s, MPI_Comm comm, bool gpu_aware,
                                                  const EngineSetup& setup, GridSeries series);
#endif

std::unique_ptr<GridEngine> make_engine(const Scene& scene, GridSeries series, MPI_Comm comm,
                                        const EngineSetup& setup) {
  Scene s = detail::prepare_engine(scene, comm, setup, false);
  s.field_type = kGridFieldType;
  const std::string where =
      (s.grid_field.file.empty() ? "field" : "field.file '" + s.grid_field.file + "'") +
      (s.grid_field.stride > 1 && !s.grid_field.file.empty() ? " at field.stride = " + std::to_string(s.grid_field.stride)
                                                              : "");
  // The same series on every rank: the checks agree without a collective.
  detail::check_grid_covers(series.geometry(), s, where);
  detail::check_grid_times(series, s, where);
  switch (resolve_backend(setup.backend)) {
    case BackendKind::cuda:
#ifdef DRIFT_HAVE_CUDA
      return make_cuda_grid_engine(s, comm, detail::gpu_aware_mpi(s), setup, std::move(series));
#else
      throw Error(
          "backend 'cuda' requested, but this build of drift has no CUDA backend "
          "(configure where nvcc is found, or use --backend omp)");
#endif
    default:
      return make_omp_grid_engine(s, comm, setup, std::move(series));
  }
}

namespace detail {

GridSeries read_scene_grid_on_every_rank(const Scene& s, MPI_Comm comm) {
  GridSeries series;
  std::string mine;
  try {
    series = read_scene_grid(s);
  } catch (const std::exception& e) {
    mine = e.what();
  }
  // A file one rank cannot read stops every rank, with that rank's message.
  const std::string failure = first_failure(mine, comm);
  if (!failure.empty()) throw Error(failure, 2);
  return series;
}

}  // namespace detail

}  // namespace drift
