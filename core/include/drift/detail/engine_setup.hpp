// What every make_engine does around building a Simulation: the checks of the scene and
// the setup (collective), the backend's per-rank setup, and the backend choice. Shared by
// the library's built-in fields (engine.cpp) and a user's field (drift/user_field.hpp).
#pragma once

#include <mpi.h>

#include "drift/engine.hpp"
#include "drift/scene.hpp"

namespace drift::detail {

/// The scene an engine runs: `scene` validated (validate_scene), its initial particles
/// checked (check_initial_particles) and, for a user's field (`user_field`), field.type
/// set to "user". Collective: every rank throws the same drift::Error, or none does.
Scene prepare_engine(const Scene& scene, MPI_Comm comm, const EngineSetup& setup, bool user_field);

/// Refuses what only a device backend can do (migration.gpu_aware = "on"), before an
/// OpenMP engine is built.
void check_host_backend(const Scene& scene);

/// Without OMP_NUM_THREADS, the ranks sharing a node split its cores between them.
void share_cores_between_ranks(MPI_Comm comm);

/// Whether MPI is handed device buffers (migration.gpu_aware, and what MPI reports).
bool gpu_aware_mpi(const Scene& scene);

#ifdef DRIFT_HAVE_CUDA
/// Throws drift::Error when no CUDA device is visible; else this rank takes the devices of
/// its node round robin.
void use_rank_device(MPI_Comm comm);
#endif

}  // namespace drift::detail
