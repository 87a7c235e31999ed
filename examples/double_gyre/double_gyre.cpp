// The double gyre (Froyland & Padberg 2009) as a user field: particles on a lattice over
// [0, 2] x [0, 1] advected for one period, with initial.csv, final.csv and, where drift
// has its viewer, frames of the field and the decomposition.
//   double_gyre OUT [STEPS]
#include <mpi.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "drift/drift.hpp"
#include "drift/user_field.hpp"
#ifdef DRIFT_HAVE_VIZ
#include "drift/viz/viewer.hpp"
#endif

/// psi = A sin(pi f(x, t)) sin(pi y), f = a(t) x^2 + b(t) x, a = eps sin(w t), b = 1 - 2 a.
struct DoubleGyre {
  double A = 0.25, eps = 0.25, omega = 2 * drift::pi<double>();

  /// The field at one time: a and b are taken once per stage, not once per particle.
  template <class Real>
  struct Slice {
    Real A, a, b;
    DRIFT_INLINE drift::Vec2<Real> velocity(Real x, Real y) const {
      const Real f = a * x * x + b * x, dfdx = Real(2) * a * x + b;
      Real sf, cf, sy, cy;
      drift::sincospi(f, &sf, &cf);
      drift::sincospi(y, &sy, &cy);
      const Real pa = drift::pi<Real>() * A;
      return {-pa * sf * cy, pa * cf * sy * dfdx};
    }
  };
  template <class Real>
  Slice<Real> at(double t) const {
    const double a = eps * std::sin(omega * t);
    return {Real(A), Real(a), Real(1 - 2 * a)};
  }
  template <class Real>
  DRIFT_INLINE drift::Vec2<Real> velocity(Real x, Real y, Real t) const {
    const Real a = Real(eps) * std::sin(Real(omega) * t);
    return Slice<Real>{Real(A), a, Real(1) - Real(2) * a}.velocity(x, y);
  }
};

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  const std::string out = argc > 1 ? argv[1] : "out/double_gyre";
  const long long steps = argc > 2 ? std::atoll(argv[2]) : 400;
  int code = 0;
  try {
    const drift::Scene scene = drift::SceneBuilder("double_gyre")
                                   .set("domain.hi", std::vector<double>{2.0, 1.0})
                                   .set("particles.distribution", "lattice")
                                   .set("particles.count", 5000)
                                   .set("time.dt", 1.0 / double(steps))  // one period, t = 0 .. 1
                                   .set("time.steps", steps)
                                   .set("balance.mode", "every")
                                   .set("balance.every", 50)
                                   .set("viz.width", 800)
                                   .set("viz.height", 480)
                                   .build();
    auto engine = drift::make_engine(scene, DoubleGyre{}, MPI_COMM_WORLD);
    if (rank == 0) drift::prepare_output_dir(out);
    MPI_Barrier(MPI_COMM_WORLD);
    auto all = engine->gather_particles(0);
    if (rank == 0) drift::write_particles_csv(out + "/initial.csv", all);
#ifdef DRIFT_HAVE_VIZ
    drift::viz::Viewer viewer(engine->scene(), out, MPI_COMM_WORLD);
#endif
    const long long every = steps / 4;
    while (engine->step() < scene.steps) {
#ifdef DRIFT_HAVE_VIZ
      if (engine->step() % every == 0) viewer.frame(*engine);
#endif
      engine->advance(every);
    }
#ifdef DRIFT_HAVE_VIZ
    viewer.frame(*engine);
#endif
    all = engine->gather_particles(0);
    if (rank == 0) {
      drift::write_particles_csv(out + "/final.csv", all);
      std::printf("double gyre: %zu particles, %lld steps on %d rank(s) (%s), t = %g; wrote %s/\n", all.size(),
                  (long long)engine->step(), engine->nranks(), engine->backend_name().c_str(), engine->time(),
                  out.c_str());
    }
  } catch (const drift::Error& e) {
    if (rank == 0) std::fprintf(stderr, "double_gyre: error: %s\n", e.what());
    code = e.exit_code();
  }
  MPI_Finalize();
  return code;
}
