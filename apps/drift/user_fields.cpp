// Engines of the user-door copies of the built-in fields, for `drift bench step`. Compiled
// as CUDA where drift has the CUDA backend, as a user's field file is.
#include "user_fields.hpp"

#include "bench.hpp"
#include "drift/user_field.hpp"

namespace drift::app {

std::unique_ptr<Engine> make_user_field_engine(const std::string& name, const Scene& scene, BackendKind backend,
                                               MPI_Comm comm) {
  EngineSetup setup;
  setup.backend = backend;
  if (name == "user-vortex") return make_engine(scene, UserVortex{1.0 / scene.field.period}, comm, setup);
  if (name == "user-rotation")
    return make_engine(scene, UserRotation{scene.field.amplitude, 1.0 / scene.field.period}, comm, setup);
  throw Error("no user field '" + name + "'");
}

}  // namespace drift::app
