// `drift plan`: the cheapest integrator, dt and precision that meet a scene's
// accuracy.tolerance, from short pilot runs.
#pragma once

#include <mpi.h>

#include <cstdint>
#include <string>
#include <vector>

namespace drift::app {

struct PlanArgs {
  std::string scene_path;
  std::vector<std::string> sets;
  std::uint64_t pilot_particles = 256;  ///< particles of the pilot runs (the scene's first ids)
  std::string backend = "auto";
  double dt_min = 0, dt_max = 0;  ///< the dt searched (0: no bound; dt_max 0 = the whole span)
  std::string write;  ///< write the scene with the recommendation applied here (empty = no file)
  std::string json;   ///< write the candidates and the recommendation here (empty = no file)
};

/// Runs the pilots on rank 0 and prints every candidate with its predicted error and
/// cost (and writes them to `json`; docs/REFERENCE.md gives its keys). Exit code 0 with a
/// recommendation, 2 for bad input, 3 when no candidate meets the tolerance (the JSON is
/// written then too, its "recommended" null).
int plan(MPI_Comm comm, const PlanArgs& a);

}  // namespace drift::app
