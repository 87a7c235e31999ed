// How `drift plan` predicts. For each integrator of order p it walks dt from coarse to
// fine, halving it: from the whole span in one step to the span over the scene's steps
// times 2^-k, within --dt-min and --dt-max. At each dt the pilot runs the scene's whole time span with a
// few of its particles:
//   float64: Richardson's estimate from dt and dt/2, |x(dt) - x(dt/2)| / (1 - 2^-p) (the
//            dt/2 run is the next finer dt's own coarse run);
//   float32 (plain, and with compensated positions): the distance to the float64 run at
//            dt/2 (truncation and rounding together), plus that run's own estimate.
// A dt is outside the error model where the pilots left the flow (the estimate is not
// finite or exceeds the domain) or where halving the dt before it shrank the estimate by
// less than a quarter of 2^p. The walk stops two dt after the first whose float64 error
// meets the tolerance (finer ones take more steps; two allow for a cost per step that
// changes with dt), where the float64 estimate stops falling (float64's rounding floor), or
// where the pilots would take too long (kPilotWork).
// rk45 is tried at a per-sub-step tolerance of 1/50 of the target, against a DP5 run
// at dt/16. Each candidate's cost is the scene's particles times its steps over the
// particle-steps per second measured for that variant at its own dt on this backend (the
// fastest of repeated timings). The cheapest candidate predicted within half the tolerance
// (kMargin) is recommended; the table says why each other one lost.
// A gridded field adds its model to the search: bilinear and bicubic interpolation of every
// node, every 2nd, 4th and 8th (field.stride), as far as the grid allows. Each model gets the
// whole search above; its error then also counts its distance from the most faithful model
// (cubic, every node), measured at that model's most accurate float64 candidate.
// A dt the engine refuses (a step across more of a series' frames than it holds) is left
// out, and the plan lists it with the engine's message.
#include "plan.hpp"

#include "distance.hpp"
#include "rank0.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <optional>

#include "drift/engine.hpp"
#include "drift/error.hpp"
#include "drift/integrators.hpp"
#include "drift/output.hpp"
#include "drift/scene.hpp"

#include <nlohmann/json.hpp>

namespace drift::app {

namespace {

/// A candidate qualifies when its predicted error is at most this fraction of the
/// tolerance: the pilots see only a sample of the particles (the first ids), and the
/// largest error over all of them is larger (measured up to 1.15x on the vortex with
/// 64 of 512 particles).
constexpr double kMargin = 0.5;
/// The most particle-steps one pilot may take, a step counting as 1,000 particles at least
/// (its fixed cost); finer dt are not tried past it.
constexpr double kPilotWork = 5e7;

/// A gridded field's model: its interpolation and the nodes it keeps (field.stride).
struct GridModel {
  Interpolation interpolation = Interpolation::cubic;
  int stride = 1;
  std::string name() const {
    return std::string(interpolation == Interpolation::cubic ? "cubic" : "linear") + "/" + std::to_string(stride);
  }
  bool operator==(const GridModel& o) const { return interpolation == o.interpolation && stride == o.stride; }
};

struct Candidate {
  std::string integrator, precision;
  int order;
  double dt;
  std::int64_t steps;
  double error = 0, seconds = 0;
  double adaptive_tolerance = 0;  ///< rk45 only
  std::string outside;            ///< why the error estimate cannot be trusted here (empty: it can)
  std::optional<GridModel> model;  ///< a gridded field's model; none for other fields
  double model_error = 0;          ///< the model's distance from the most faithful one (within error)
};

/// What every search shares: the span, the dt range, the pilots and the box's diagonal.
struct SearchRange {
  double span, dt_min, dt_max, size;
  std::uint64_t pilot_n;
  BackendKind backend;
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

std::string g4(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

ParticleData run_pilot(const Scene& s, BackendKind b) {
  auto e = make_engine(s, b, MPI_COMM_SELF);
  e->advance(s.steps);
  return e->gather_particles(0);
}

/// Particle-steps per second of a scene variant at its own dt on the backend: up to 1e5 of
/// its particles, blocks of up to 4 steps after one untimed step, the fastest block of at
/// least 3 and at most 12, stopping once the two fastest are within 5 % (a busy machine only
/// adds time). A variant of few steps starts again from its first step where its span ends.
double measure_rate(Scene s, BackendKind b) {
  const std::uint64_t n = std::clamp<std::uint64_t>(s.initial.count, 1000, 100000);
  s.initial.count = n;
  const std::int64_t block = std::clamp<std::int64_t>(s.steps - 1, 1, 4);
  std::unique_ptr<Engine> e;
  std::vector<double> times;
  for (int rep = 0; rep < 12; ++rep) {
    if (!e || e->step() + block > s.steps) {
      e = make_engine(s, b, MPI_COMM_SELF);
      if (s.steps > block) e->advance(1);
    }
    const auto t0 = std::chrono::steady_clock::now();
    e->advance(block);
    times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    std::sort(times.begin(), times.end());
    if (times.size() >= 3 && times[1] <= 1.05 * times[0]) break;
  }
  return double(n) * double(block) / std::max(times.front(), 1e-9);
}

/// The dt walk of every fixed-step method and rk45's two tries for `scene`, appended to
/// cands; finest and coarsest widen to the dt tried; `refused` gathers the engine's
/// messages for the dt it refused, with the smallest and largest such dt.
void search(const Scene& scene, const SearchRange& q, std::vector<Candidate>& cands, double& finest,
            double& coarsest, std::map<std::string, std::pair<double, double>>& refused) {
  // A dt the engine refuses (a step across more of a series' frames than it holds) is no
  // candidate: the search goes on without it, and the plan says which it left out.
  const auto refuse = [&](const Error& e, double dt) {
    auto& range = refused.try_emplace(e.what(), dt, dt).first->second;
    range.first = std::min(range.first, dt);
    range.second = std::max(range.second, dt);
  };
  const std::vector<std::pair<std::string, int>> methods = {
      {"euler", 1}, {"heun", 2}, {"rk4", 4}, {"dp5", 5}};
  for (const auto& [integ, order] : methods) {
    ParticleData coarse;  // the float64 run of coarse_steps (the level before's fine run)
    std::int64_t coarse_steps = -1, before_steps = -1;
    double before = -1;         // the float64 estimate one level coarser (of before_steps)
    double previous = -1;       // and the one before that
    std::size_t before_at = 0;  // where that level's candidates start in cands
    int met = 0;
    // From the whole span in one step: the scene's steps times 2^-k, k from log2(steps) down.
    for (int k = int(std::ceil(std::log2(double(scene.steps))));; --k) {
      const std::int64_t steps =
          std::max<std::int64_t>(1, std::llround(double(scene.steps) * std::ldexp(1.0, -k)));
      if (steps == before_steps) continue;  // the same level again: coarse levels round to 1 step
      const double dt = q.span / double(steps);
      if (dt > q.dt_max * (1 + 1e-12)) continue;
      if (dt < q.dt_min * (1 - 1e-12) || 2.0 * double(steps) * double(std::max<std::uint64_t>(q.pilot_n, 1000)) > kPilotWork)
        break;
      ParticleData fine, f32, f32k;
      try {
        if (coarse_steps != steps) coarse = run_pilot(variant(scene, integ, "float64", dt, steps, q.pilot_n), q.backend);
        fine = run_pilot(variant(scene, integ, "float64", dt / 2, 2 * steps, q.pilot_n), q.backend);
        f32 = run_pilot(variant(scene, integ, "float32", dt, steps, q.pilot_n), q.backend);
        f32k = run_pilot(variant(scene, integ, "float32+kahan", dt, steps, q.pilot_n), q.backend);
      } catch (const Error& e) {
        refuse(e, dt);  // the walk goes on to finer dt
        before = previous = -1;
        before_steps = steps;
        coarse_steps = -1;
        continue;
      }
      const double rich = max_distance(coarse, fine, scene) / (1 - std::ldexp(1.0, -order));
      const double fine_err = rich * std::ldexp(1.0, -order);
      std::string outside;
      if (!std::isfinite(rich) || rich > q.size) outside = "the pilots left the flow";
      // The level before was outside the model unless refining its dt by r (about 2) shrank
      // the estimate by a quarter of r^p or more (or this one is at float64's rounding floor).
      const double r = double(steps) / double(before_steps), expected = std::pow(r, order);
      if (before >= 0 && rich > 1e-13 * q.size && before < 0.25 * expected * rich) {
        char why[96];
        std::snprintf(why, sizeof why, "the error fell %.2gx to dt/%.3g (order %d: %.3gx)", before / rich, r,
                      order, expected);
        for (std::size_t i = before_at; i < cands.size(); ++i)
          if (cands[i].outside.empty()) cands[i].outside = why;
      }
      const double work = double(scene.initial.count) * double(steps);
      const auto rate = [&](const char* prec) {
        return measure_rate(variant(scene, integ, prec, dt, steps, scene.initial.count), q.backend);
      };
      before_at = cands.size();
      cands.push_back({integ, "float64", order, dt, steps, rich, work / rate("float64"), 0, outside, std::nullopt, 0});
      cands.push_back({integ, "float32", order, dt, steps, max_distance(f32, fine, scene) + fine_err,
                       work / rate("float32"), 0, outside, std::nullopt, 0});
      cands.push_back({integ, "float32+kahan", order, dt, steps, max_distance(f32k, fine, scene) + fine_err,
                       work / rate("float32+kahan"), 0, outside, std::nullopt, 0});
      finest = finest > 0 ? std::min(finest, dt) : dt;
      coarsest = std::max(coarsest, dt);
      previous = before;
      before = rich;
      before_steps = steps;
      coarse = fine;
      coarse_steps = 2 * steps;
      if (outside.empty() && rich <= kMargin * scene.accuracy_tolerance && ++met == 2) break;
      // Past float64's rounding floor a finer dt only costs more: the estimate is tiny (below
      // 1e-9 of the domain) and no smaller than that of the dt before.
      if (previous >= 0 && rich >= previous && rich < 1e-9 * q.size) break;
    }
  }
  // rk45: its error follows its tolerance, not dt (the global error measured 30-89x the
  // per-sub-step tolerance), so it is tried at a per-sub-step tolerance of 1/50 of the
  // target, at 8x and 2x the scene's dt, against a DP5 run at dt/16.
  // Below about 1e-13 per sub-step float64 rounding decides, and rk45 would only
  // spend its max_substeps: it is not tried there.
  std::vector<std::int64_t> rk45_steps;
  for (int k : {3, 1}) {
    const std::int64_t steps = std::max<std::int64_t>(1, std::llround(double(scene.steps) / std::ldexp(1.0, k)));
    const double dt = q.span / double(steps);
    if (dt <= q.dt_max * (1 + 1e-12) && dt >= q.dt_min * (1 - 1e-12)) rk45_steps.push_back(steps);
  }
  if (scene.accuracy_tolerance / 50 >= 1e-13 && !rk45_steps.empty()) {
    const double tol = scene.accuracy_tolerance / 50;
    const ParticleData ref = run_pilot(
        variant(scene, "dp5", "float64", q.span / double(16 * scene.steps), 16 * scene.steps, q.pilot_n),
        q.backend);
    for (const std::int64_t steps : rk45_steps) {
      const double dt = q.span / double(steps);
      Scene v = variant(scene, "rk45", "float64", dt, steps, q.pilot_n);
      v.integrator_params.tolerance = tol;
      ParticleData run;
      try {
        run = run_pilot(v, q.backend);
      } catch (const Error& e) {
        refuse(e, dt);
        continue;
      }
      const double err = max_distance(run, ref, scene);
      v.initial.count = scene.initial.count;
      const double r = measure_rate(v, q.backend);
      Candidate c{"rk45", "float64", 5, dt, steps, err, double(scene.initial.count) * double(steps) / r, tol,
                  "",     std::nullopt, 0};
      cands.push_back(c);
    }
  }
}

/// The scene with a gridded field's model.
Scene with_model(const Scene& scene, const GridModel& m) {
  Scene s = scene;
  s.interpolation = m.interpolation;
  s.grid_field.stride = m.stride;
  return s;
}

/// The models of the scene's grid the plan tries: cubic, then linear, each at strides 1, 2, 4
/// and 8 as long as the pilots' engine accepts them (the kept nodes cover the domain, cubic
/// has 4 x 4 of them); what it refused goes to `skipped`.
std::vector<GridModel> grid_models(const Scene& scene, BackendKind b, std::vector<std::string>& skipped) {
  std::vector<GridModel> models;
  for (Interpolation in : {Interpolation::cubic, Interpolation::linear})
    for (int stride : {1, 2, 4, 8}) {
      const GridModel m{in, stride};
      Scene s = variant(with_model(scene, m), scene.integrator, "float64", scene.dt, 1, 1);
      try {
        make_engine(s, b, MPI_COMM_SELF);
      } catch (const Error& e) {
        skipped.push_back(m.name() + ": " + e.what());
        break;  // a coarser one fails too
      }
      models.push_back(m);
    }
  if (models.empty()) throw Error(skipped.front(), 2);  // even linear on every node was refused
  return models;
}

/// Adds to each grid model's candidates its distance from the most faithful model (the
/// first): both run with the most accurate float64 candidate of the first, in the error
/// model, and the same pilots. Prints each model's distance.
void add_model_errors(const Scene& scene, const std::vector<GridModel>& models, const SearchRange& q,
                      std::vector<Candidate>& cands) {
  const Candidate* ref = nullptr;
  for (const auto& c : cands)
    if (c.model == models.front() && c.precision == "float64" && c.outside.empty() &&
        (!ref || c.error < ref->error))
      ref = &c;
  if (!ref) {
    for (auto& c : cands)
      if (c.outside.empty()) c.outside = "no candidate of the " + models.front().name() + " model to measure against";
    return;
  }
  const Candidate r = *ref;
  const auto pilot = [&](const GridModel& m) {
    Scene v = variant(with_model(scene, m), r.integrator, "float64", r.dt, r.steps, q.pilot_n);
    if (r.adaptive_tolerance > 0) v.integrator_params.tolerance = r.adaptive_tolerance;
    return run_pilot(v, q.backend);
  };
  const ParticleData best = pilot(models.front());
  std::printf("grid models: the pilots' distance from %s (every node, cubic where it has 4 x 4) with %s float64 at dt %.4g:",
              models.front().name().c_str(), r.integrator.c_str(), r.dt);
  for (const GridModel& m : models) {
    const double e = m == models.front() ? 0.0 : max_distance(pilot(m), best, scene);
    std::printf(" %s %.3g%s", m.name().c_str(), e, &m == &models.back() ? "\n" : ",");
    for (auto& c : cands)
      if (c.model == m) {
        c.model_error = e;
        c.error += e;
      }
  }
}
}  // namespace

int plan(MPI_Comm comm, const PlanArgs& a) {
  return on_rank0(comm, [&] {
    const Scene scene = load_scene(a.scene_path, a.sets);
    if (!(scene.accuracy_tolerance > 0))
      throw Error(scene.source + ": drift plan needs accuracy.tolerance > 0 (in the scene or --set)", 2);
    if (scene.steps < 1) throw Error(scene.source + ": drift plan needs time.steps >= 1", 2);
    const double span = scene.dt * double(scene.steps);
    const double dt_max = a.dt_max > 0 ? a.dt_max : span;
    const double dt_min = a.dt_min > 0 ? a.dt_min : 0.0;
    if (!(dt_min <= dt_max))
      throw Error("drift plan: the dt range is empty: --dt-min " + g4(dt_min) + " is above --dt-max " +
                      g4(dt_max),
                  2);
    const BackendKind backend = resolve_backend(parse_backend_kind(a.backend));
    const std::uint64_t pilot_n = std::min<std::uint64_t>(a.pilot_particles, scene.initial.count);
    std::printf(
        "drift plan: %s: %llu particles over t = %.6g (%lld steps of %.4g), tolerance %.3g; pilots of %llu "
        "particles on the %s backend\n",
        scene.source.c_str(), (unsigned long long)scene.initial.count, span, (long long)scene.steps, scene.dt,
        scene.accuracy_tolerance, (unsigned long long)pilot_n, to_string(backend));
    const double size = std::hypot(scene.hi_x - scene.lo_x, scene.hi_y - scene.lo_y);

    std::vector<GridModel> models;  // a gridded field's models, the most faithful first
    std::vector<std::string> skipped;
    if (scene.field_type == kGridFieldType) models = grid_models(scene, backend, skipped);
    const SearchRange q{span, dt_min, dt_max, size, pilot_n, backend};
    std::vector<Candidate> cands;
    double finest = 0, coarsest = 0;
    std::map<std::string, std::pair<double, double>> refused;
    if (models.empty()) {
      search(scene, q, cands, finest, coarsest, refused);
    } else {
      for (const GridModel& m : models) {
        const std::size_t first = cands.size();
        search(with_model(scene, m), q, cands, finest, coarsest, refused);
        for (std::size_t i = first; i < cands.size(); ++i) cands[i].model = m;
      }
      add_model_errors(scene, models, q, cands);
    }
    if (coarsest > 0)
      std::printf("searched dt from %.4g to %.4g (each method from coarse to fine, to two dt within the tolerance)\n",
                  coarsest, finest);
    for (const auto& [why, range] : refused)
      std::printf("not tried: dt %.4g%s%s: %s\n", range.second, range.first < range.second ? " to " : "",
                  range.first < range.second ? g4(range.first).c_str() : "", why.c_str());
    if (cands.empty() && !refused.empty()) throw Error("drift plan: the engine refused every dt: " + refused.begin()->first, 2);
    if (cands.empty())
      throw Error("drift plan: no dt of the search lies within --dt-min " + g4(dt_min) +
                      " and --dt-max " + g4(dt_max) + " (the span is " + g4(span) + ")",
                  2);
    std::sort(cands.begin(), cands.end(),
              [](const Candidate& x, const Candidate& y) { return x.seconds < y.seconds; });
    const Candidate* best = nullptr;
    const Candidate* most_accurate = nullptr;
    for (const auto& c : cands) {
      if (!c.outside.empty()) continue;
      if (!best && c.error <= kMargin * scene.accuracy_tolerance) best = &c;
      if (!most_accurate || c.error < most_accurate->error) most_accurate = &c;
    }
    // A grid's plan has a column more: the model (interpolation/stride).
    const bool grid = !models.empty();
    if (grid) {
      std::printf("grid models tried:");
      for (const GridModel& m : models) std::printf(" %s", m.name().c_str());
      std::printf(" (interpolation/stride)\n");
      for (const auto& why : skipped) std::printf("not tried: %s\n", why.c_str());
    }
    std::printf("%-6s %-13s %s%12s %10s %14s %12s  %s\n", "method", "prec", grid ? "field     " : "", "dt", "steps",
                "pred. error", "pred. s", "verdict");
    for (const auto& c : cands) {
      char verdict[160];
      if (&c == best)
        std::snprintf(verdict, sizeof verdict, "<- recommended");
      else if (!c.outside.empty())
        std::snprintf(verdict, sizeof verdict, "outside the error model: %s", c.outside.c_str());
      else if (c.error > kMargin * scene.accuracy_tolerance)
        std::snprintf(verdict, sizeof verdict, "error above half the tolerance");
      else
        std::snprintf(verdict, sizeof verdict, "meets it at %.2fx the recommended cost", c.seconds / best->seconds);
      char field[16] = "";
      if (c.model) std::snprintf(field, sizeof field, "%-9s ", c.model->name().c_str());
      std::printf("%-6s %-13s %s%12.5g %10lld %14.3e %12.4g  %s\n", c.integrator.c_str(), c.precision.c_str(), field,
                  c.dt, (long long)c.steps, c.error, c.seconds, verdict);
    }
    if (!a.json.empty()) {
      nlohmann::json j;
      j["scene"] = scene.source;
      j["backend"] = to_string(backend);
      j["tolerance"] = scene.accuracy_tolerance;
      j["particles"] = scene.initial.count;
      j["span"] = span;
      j["pilot_particles"] = pilot_n;
      const auto entry = [&](const Candidate& c) {
        nlohmann::json e = {{"integrator", c.integrator},
                            {"precision", c.precision},
                            {"order", c.order},
                            {"dt", c.dt},
                            {"steps", c.steps},
                            {"predicted_error", c.error},
                            {"predicted_seconds", c.seconds}};
        if (c.adaptive_tolerance > 0) e["adaptive_tolerance"] = c.adaptive_tolerance;
        if (c.model) {
          e["interpolation"] = c.model->interpolation == Interpolation::cubic ? "cubic" : "linear";
          e["stride"] = c.model->stride;
          e["model_error"] = c.model_error;
        }
        if (!c.outside.empty()) e["outside_error_model"] = c.outside;
        return e;
      };
      j["candidates"] = nlohmann::json::array();
      for (const auto& c : cands) j["candidates"].push_back(entry(c));
      j["recommended"] = best ? entry(*best) : nlohmann::json(nullptr);
      write_file_atomic(a.json, j.dump(2) + "\n");
    }
    if (!best) {
      if (!most_accurate) most_accurate = &cands.front();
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
    std::string model;
    if (best->model)
      model = std::string(" --set field.interpolation=") +
              (best->model->interpolation == Interpolation::cubic ? "cubic" : "linear") +
              " --set field.stride=" + std::to_string(best->model->stride);
    std::printf(
        "recommended: --set integrator=%s --set precision=%s%s%s%s --set time.dt=%.17g --set time.steps=%lld\n",
        best->integrator.c_str(), kahan ? "float32" : best->precision.c_str(),
        kahan ? " --set compensation=kahan" : "", adaptive, model.c_str(), best->dt, (long long)best->steps);
    if (!a.write.empty()) {
      Scene out = scene;
      out.integrator = best->integrator;
      apply_precision(out, best->precision);
      if (best->adaptive_tolerance > 0) out.integrator_params.tolerance = best->adaptive_tolerance;
      out.dt = best->dt;
      out.steps = best->steps;
      if (best->model) out = with_model(out, *best->model);
      write_file_atomic(a.write, to_toml(out));
      std::printf("wrote %s (run it with: drift run %s)\n", a.write.c_str(), a.write.c_str());
    }
    return 0;
  });
}

}  // namespace drift::app
