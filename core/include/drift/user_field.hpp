// Your own velocity field: a functor compiled in your translation unit, run by the
// same engine as the built-in fields (integrators, migration, balance, checkpoints,
// outputs). docs/API.md shows a whole program.
//
// A field is a copyable struct with
//   template <class Real>
//   DRIFT_INLINE drift::Vec2<Real> velocity(Real x, Real y, Real t) const;
// (a velocity for one precision works too: float32 runs call it with the arguments
// promoted). It may also give the field frozen at one time, which the engine then builds
// once per stage on the host instead of evaluating time factors per particle:
//   Slice at(double t) const;   // Slice: a struct with velocity(Real x, Real y) const
// The struct is copied to the device by value: it may hold numbers and pointers to
// device memory (CUDA) or host memory (OpenMP), but no std::vector or other owner.
//
// Compile the file that calls make_engine with nvcc (a .cu file, or a .cpp marked
// LANGUAGE CUDA) for the CUDA backend and the OpenMP one, or with the host compiler for
// the OpenMP backend alone.
#pragma once

#include <mpi.h>

#include <memory>
#include <type_traits>

#include "drift/attribute_row.hpp"
#include "drift/detail/backend_omp.hpp"
#include "drift/detail/engine_setup.hpp"
#include "drift/detail/field_source.hpp"
#include "drift/detail/simulation.hpp"
#include "drift/engine.hpp"
#include "drift/error.hpp"
#if defined(__CUDACC__) && defined(DRIFT_HAVE_CUDA)
#include "drift/detail/backend_cuda.cuh"
#define DRIFT_USER_FIELD_CUDA 1
#else
#define DRIFT_USER_FIELD_CUDA 0
#endif

namespace drift {

namespace detail {
template <class Real, class Backend, class F, class U>
std::unique_ptr<FieldEngine<F>> make_user_engine(const Scene& s, const F& field, const U& update, MPI_Comm comm,
                                                 bool gpu_aware, const EngineSetup& setup) {
  using Sim = Simulation<Real, Backend, UserEngineBase<F, U>>;
  return std::make_unique<Sim>(s, comm, gpu_aware, setup.restart, setup.particles, UserFieldSource<F>{field},
                               update);
}
template <class Backend, class F, class U>
std::unique_ptr<FieldEngine<F>> make_user_engine(const Scene& s, const F& field, const U& update, MPI_Comm comm,
                                                 bool gpu_aware, const EngineSetup& setup) {
  if (s.precision == Precision::float32)
    return make_user_engine<float, Backend>(s, field, update, comm, gpu_aware, setup);
  return make_user_engine<double, Backend>(s, field, update, comm, gpu_aware, setup);
}
}  // namespace detail

/// Creates an engine that advects the scene's particles in `field` and runs `update` on
/// their user attributes after every step (drift/attribute_row.hpp), collective over
/// `comm` as the built-in make_engine; the scene's field.type is ignored and reads "user"
/// in its outputs. `setup.backend = automatic` takes CUDA where this file was compiled
/// with nvcc, drift was built with CUDA and a GPU is visible, else OpenMP. Throws
/// drift::Error, the same on every rank, as make_engine does.
template <class F, class U, class = std::enable_if_t<!std::is_convertible<F, MPI_Comm>::value>>
std::unique_ptr<FieldEngine<F>> make_engine(const Scene& scene, const F& field, const U& update, MPI_Comm comm,
                                            const EngineSetup& setup = {}) {
  static_assert(std::is_trivially_copyable<F>::value,
                "a drift field is copied to the device by value: keep numbers and pointers in it, not owners "
                "such as std::vector");
  static_assert(std::is_trivially_copyable<U>::value,
                "a drift attribute update is copied to the device by value: keep numbers and pointers in it, not "
                "owners such as std::vector");
  const Scene s = detail::prepare_engine(scene, comm, setup, true);
  if (detail::updates<U> && s.user_attributes.empty())
    throw Error("an attribute update was given, but the scene declares no [[attribute]] for it to update");
  BackendKind backend = setup.backend;
  if (backend == BackendKind::automatic)
    backend = DRIFT_USER_FIELD_CUDA && cuda_device_count() > 0 ? BackendKind::cuda : BackendKind::omp;
  if (backend == BackendKind::cuda) {
#if DRIFT_USER_FIELD_CUDA
    detail::use_rank_device(comm);
    return detail::make_user_engine<CudaBackend>(s, field, update, comm, detail::gpu_aware_mpi(s), setup);
#else
    throw Error(cuda_backend_built()
                    ? "backend 'cuda' requested, but the file that calls drift::make_engine with this field was "
                      "not compiled with nvcc (compile it as CUDA: a .cu file, or LANGUAGE CUDA in CMake)"
                    : "backend 'cuda' requested, but this build of drift has no CUDA backend");
#endif
  }
  detail::check_host_backend(s);
  detail::share_cores_between_ranks(comm);
  return detail::make_user_engine<OmpBackend>(s, field, update, comm, false, setup);
}

/// Creates an engine that advects the scene's particles in `field`; its user attributes
/// stay as they start.
template <class F, class = std::enable_if_t<!std::is_convertible<F, MPI_Comm>::value>>
std::unique_ptr<FieldEngine<F>> make_engine(const Scene& scene, const F& field, MPI_Comm comm,
                                            const EngineSetup& setup = {}) {
  return make_engine(scene, field, NoUpdate{}, comm, setup);
}

}  // namespace drift
