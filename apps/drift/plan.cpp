// How `drift plan` predicts. For each candidate (integrator of order p, precision,
// dt = the scene's dt times a power of two) the pilot runs the scene's whole time
// span with a few of its particles:
//   float64: Richardson's estimate from dt and dt/2, |x(dt) - x(dt/2)| / (1 - 2^-p);
//   float32 (plain, and with compensated positions): the distance to the float64
//            run at dt/2 (truncation and rounding together), plus that run's own
//            estimate.
// rk45 is tried at a per-sub-step tolerance of 1/50 of the target, against a DP5 run
// at dt/16. The cost is the scene's particles times the candidate's steps over the
// particle-steps per second measured for that variant on this backend. The cheapest
// candidate predicted within half the tolerance (kMargin) is recommended.
#include "plan.hpp"

#include "distance.hpp"
#include "rank0.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>

#include "drift/engine.hpp"
#include "drift/error.hpp"
#include "drift/integrators.hpp"
#include "drift/output.hpp"
#include "drift/scene.hpp"

namespace drift::app {

namespace {

/// A candidate qualifies when its predicted error is at most this fraction of the
/// tolerance: the pilots see only a sample of the particles (the first ids), and the
/// largest error over all of them is larger (measured up to 1.15x on the vortex with
/// 64 of 512 particles).
constexpr double kMargin = 0.5;

struct Candidate {
  std::string integrator, precision;
  int order;
  double dt;
  std::int64_t steps;
  double error = 0, seconds = 0;
  double adaptive_tolerance = 0;  ///< rk45 only
};

/// "float64", "float32", or "float32+kahan" (float32 with compensated positions).
void apply_precision(Scene& s, const std::string& prec) {
  s.precision = prec == "float64" ? Precision::float64 : Precision::float32;
  s.compensation = prec == "float32+kahan" ? Compensation::kahan : Compensation::off;
}

/// The scene with another integrator, precision and dt over the same time span.
Scene variant(const Scene& base, const std::string& integ, const std::string& prec, double dt,
              std::int64_t steps, std::uint64_t particles) {
  Scene s = base;
  s.integrator = integ;
  apply_precision(s, prec);
  s.dt = dt;
  s.steps = steps;
  s.initial.count = particles;
  s.initial_csv.clear();
  s.final_csv.clear();
  s.progress_seconds = 0;
  return s;
}

ParticleData run_pilot(const Scene& s, BackendKind b) {
  auto e = make_engine(s, b, MPI_COMM_SELF);
  e->advance(s.steps);
  return e->gather_particles(0);
}

/// Particle-steps per second of a scene variant on the backend (12 steps of up to 1e5
/// of its particles; the first two untimed).
double measure_rate(Scene s, BackendKind b) {
  const std::uint64_t n = std::clamp<std::uint64_t>(s.initial.count, 1000, 100000);
  s.initial.count = n;
  auto e = make_engine(s, b, MPI_COMM_SELF);
  e->advance(2);
  const auto t0 = std::chrono::steady_clock::now();
  e->advance(10);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return double(n) * 10 / std::max(wall, 1e-9);
}

}  // namespace

int plan(MPI_Comm comm, const PlanArgs& a) {
  return on_rank0(comm, [&] {
    const Scene scene = load_scene(a.scene_path, a.sets);
    if (!(scene.accuracy_tolerance > 0))
      throw Error(scene.source + ": drift plan needs accuracy.tolerance > 0 (in the scene or --set)", 2);
    if (scene.steps < 1) throw Error(scene.source + ": drift plan needs time.steps >= 1", 2);
    const BackendKind backend = resolve_backend(parse_backend_kind(a.backend));
    const double span = scene.dt * double(scene.steps);
    const std::uint64_t pilot_n = std::min<std::uint64_t>(a.pilot_particles, scene.initial.count);
    std::printf(
        "drift plan: %s: %llu particles over t = %.6g (%lld steps of %.4g), tolerance %.3g; pilots of %llu "
        "particles on the %s backend\n",
        scene.source.c_str(), (unsigned long long)scene.initial.count, span, (long long)scene.steps, scene.dt,
        scene.accuracy_tolerance, (unsigned long long)pilot_n, to_string(backend));

    const std::vector<std::pair<std::string, int>> methods = {
        {"euler", 1}, {"heun", 2}, {"rk4", 4}, {"dp5", 5}};
    std::vector<Candidate> cands;
    for (const auto& [integ, order] : methods) {
      const auto rate = [&](const char* prec) {
        return measure_rate(variant(scene, integ, prec, scene.dt, 12, scene.initial.count), backend);
      };
      const double rate64 = rate("float64"), rate32 = rate("float32"), rate32k = rate("float32+kahan");
      for (int k = 3; k >= -3; --k) {
        const std::int64_t steps = std::int64_t(std::llround(double(scene.steps) / std::ldexp(1.0, k)));
        if (steps < 1 || steps > 100000000) continue;
        const double dt = span / double(steps);
        const ParticleData coarse = run_pilot(variant(scene, integ, "float64", dt, steps, pilot_n), backend);
        const ParticleData fine =
            run_pilot(variant(scene, integ, "float64", dt / 2, 2 * steps, pilot_n), backend);
        const ParticleData f32 = run_pilot(variant(scene, integ, "float32", dt, steps, pilot_n), backend);
        const ParticleData f32k =
            run_pilot(variant(scene, integ, "float32+kahan", dt, steps, pilot_n), backend);
        const double rich = max_distance(coarse, fine, scene) / (1 - std::ldexp(1.0, -order));
        const double fine_err = rich * std::ldexp(1.0, -order);
        const double work = double(scene.initial.count) * double(steps);
        cands.push_back({integ, "float64", order, dt, steps, rich, work / rate64});
        cands.push_back(
            {integ, "float32", order, dt, steps, max_distance(f32, fine, scene) + fine_err, work / rate32});
        cands.push_back({integ, "float32+kahan", order, dt, steps, max_distance(f32k, fine, scene) + fine_err,
                         work / rate32k});
      }
    }
    // rk45: its error follows its tolerance, not dt (the global error measured 30-45x the
    // per-sub-step tolerance), so it is tried at a per-sub-step tolerance of 1/50 of the
    // target, at 8x and 2x the scene's dt, against a DP5 run at dt/16.
    // Below about 1e-13 per sub-step float64 rounding decides, and rk45 would only
    // spend its max_substeps: it is not tried there.
    if (scene.accuracy_tolerance / 50 >= 1e-13) {
      const double tol = scene.accuracy_tolerance / 50;
      const ParticleData ref = run_pilot(
          variant(scene, "dp5", "float64", span / double(16 * scene.steps), 16 * scene.steps, pilot_n),
          backend);
      for (int k : {3, 1}) {
        const std::int64_t steps =
            std::max<std::int64_t>(1, std::llround(double(scene.steps) / std::ldexp(1.0, k)));
        const double dt = span / double(steps);
        Scene v = variant(scene, "rk45", "float64", dt, steps, pilot_n);
        v.integrator_params.tolerance = tol;
        const double err = max_distance(run_pilot(v, backend), ref, scene);
        v.initial.count = scene.initial.count;
        v.steps = 12;
        const double r = measure_rate(v, backend);
        Candidate c{"rk45", "float64", 5, dt, steps, err, double(scene.initial.count) * double(steps) / r};
        c.adaptive_tolerance = tol;
        cands.push_back(c);
      }
    }
    std::sort(cands.begin(), cands.end(),
              [](const Candidate& x, const Candidate& y) { return x.seconds < y.seconds; });
    const Candidate* best = nullptr;
    const Candidate* most_accurate = &cands.front();
    for (const auto& c : cands) {
      if (!best && c.error <= kMargin * scene.accuracy_tolerance) best = &c;
      if (c.error < most_accurate->error) most_accurate = &c;
    }
    std::printf("%-6s %-13s %12s %10s %14s %12s\n", "method", "prec", "dt", "steps", "pred. error",
                "pred. s");
    for (const auto& c : cands)
      std::printf("%-6s %-13s %12.5g %10lld %14.3e %12.4g%s\n", c.integrator.c_str(), c.precision.c_str(),
                  c.dt, (long long)c.steps, c.error, c.seconds, &c == best ? "  <- recommended" : "");
    if (!best) {
      std::fprintf(
          stderr,
          "drift: error: no candidate meets accuracy.tolerance = %.3g; the most accurate is %s %s with "
          "dt = %.5g (predicted error %.3e)\n",
          scene.accuracy_tolerance, most_accurate->integrator.c_str(), most_accurate->precision.c_str(),
          most_accurate->dt, most_accurate->error);
      return 3;
    }
    const bool kahan = best->precision == "float32+kahan";
    char adaptive[64] = "";
    if (best->adaptive_tolerance > 0)
      std::snprintf(adaptive, sizeof adaptive, " --set adaptive.tolerance=%.3g", best->adaptive_tolerance);
    std::printf(
        "recommended: --set integrator=%s --set precision=%s%s%s --set time.dt=%.17g --set time.steps=%lld\n",
        best->integrator.c_str(), kahan ? "float32" : best->precision.c_str(),
        kahan ? " --set compensation=kahan" : "", adaptive, best->dt, (long long)best->steps);
    if (!a.write.empty()) {
      Scene out = scene;
      out.integrator = best->integrator;
      apply_precision(out, best->precision);
      if (best->adaptive_tolerance > 0) out.integrator_params.tolerance = best->adaptive_tolerance;
      out.dt = best->dt;
      out.steps = best->steps;
      write_file_atomic(a.write, to_toml(out));
      std::printf("wrote %s (run it with: drift run %s)\n", a.write.c_str(), a.write.c_str());
    }
    return 0;
  });
}

}  // namespace drift::app
