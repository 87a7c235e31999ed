// The gridded fields of `drift bench step` (--field grid, grid-series, grid-files): the
// benchmark's vortex sampled on an N x N grid, steady, as two frames in memory, or as
// frames on disk every 10 steps (read ahead while the steps run).
#pragma once

#include <memory>
#include <string>

#include "drift/engine.hpp"
#include "drift/scene.hpp"

namespace drift::app {

/// Whether `field` names one of the benchmark's gridded fields.
bool is_grid_bench_field(const std::string& field);

/// An engine (on MPI_COMM_SELF) of the scene's vortex (field.period, at the scene's times)
/// sampled on n x n nodes of the domain. grid-files writes its frames under `scratch` (a
/// folder made and removed by the caller).
std::unique_ptr<Engine> make_grid_bench_engine(const std::string& field, const Scene& scene, std::int64_t n,
                                               BackendKind backend, const std::string& scratch);

}  // namespace drift::app
