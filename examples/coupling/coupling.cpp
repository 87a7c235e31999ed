// A coupling loop: the caller's solver decides the flow before every step and hands it to
// drift (set_field), as a CFD or ocean code would hand over its new velocities. Here the
// "solver" moves the centre of a solid-body rotation around a circle.
//   coupling OUT
#include <mpi.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "drift/drift.hpp"
#include "drift/user_field.hpp"

/// Solid-body rotation with angular velocity w about (cx, cy).
struct Rotation {
  double cx = 0.5, cy = 0.5, w = 2.0;
  template <class Real>
  DRIFT_INLINE drift::Vec2<Real> velocity(Real x, Real y, Real) const {
    return {-Real(w) * (y - Real(cy)), Real(w) * (x - Real(cx))};
  }
};

/// The solver's state after step k: the centre on a circle of radius 0.1.
Rotation solve(long long k, double dt) {
  const double a = 0.5 * double(k) * dt;
  return {0.5 + 0.1 * std::cos(a), 0.5 + 0.1 * std::sin(a), 2.0};
}

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  const std::string out = argc > 1 ? argv[1] : "out/coupling";
  int code = 0;
  try {
    const drift::Scene scene = drift::SceneBuilder("coupling")
                                   .set("particles.distribution", "gaussian")
                                   .set("particles.sigma", 0.08)
                                   .set("particles.count", 4000)
                                   .set("time.dt", 0.005)
                                   .set("time.steps", 600)
                                   .set("balance.mode", "every")
                                   .set("balance.every", 100)
                                   .build();
    auto engine = drift::make_engine(scene, solve(0, scene.dt), MPI_COMM_WORLD);
    while (engine->step() < scene.steps) {
      engine->set_field(solve(engine->step(), scene.dt));  // the solver's new flow
      engine->advance(1);
    }
    if (rank == 0) drift::prepare_output_dir(out);
    MPI_Barrier(MPI_COMM_WORLD);
    const drift::ParticleData all = engine->gather_particles(0);
    if (rank == 0) {
      drift::write_particles_csv(out + "/final.csv", all);
      drift::write_load_csv(out + "/balance.csv", engine->load_history());
      std::printf("coupling: %zu particles, %lld steps on %d rank(s), centre now (%.4f, %.4f); wrote %s/\n",
                  all.size(), (long long)engine->step(), engine->nranks(), engine->field().cx, engine->field().cy,
                  out.c_str());
    }
  } catch (const drift::Error& e) {
    if (rank == 0) std::fprintf(stderr, "coupling: error: %s\n", e.what());
    code = e.exit_code();
  }
  MPI_Finalize();
  return code;
}
