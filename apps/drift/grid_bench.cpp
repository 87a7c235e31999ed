// The gridded fields of `drift bench step` (grid_bench.hpp).
#include "grid_bench.hpp"

#include <cmath>
#include <cstdio>
#include <vector>

#include "drift/error.hpp"
#include "drift/fields.hpp"
#include "drift/grid.hpp"

namespace drift::app {

bool is_grid_bench_field(const std::string& field) {
  return field == "grid" || field == "grid-series" || field == "grid-files";
}

namespace {
GridFrame vortex_frame(const GridGeometry& g, const Scene& s, double t) {
  const VortexField<double> vortex(s.field);
  GridFrame f;
  f.u.resize(g.nodes());
  f.v.resize(g.nodes());
  for (std::int64_t j = 0; j < g.ny; ++j)
    for (std::int64_t i = 0; i < g.nx; ++i) {
      const Vec2<double> w = vortex.velocity(g.ox + double(i) * g.hx, g.oy + double(j) * g.hy, t);
      f.u[std::size_t(j * g.nx + i)] = w.x;
      f.v[std::size_t(j * g.nx + i)] = w.y;
    }
  return f;
}
}  // namespace

std::unique_ptr<Engine> make_grid_bench_engine(const std::string& field, const Scene& scene, std::int64_t n,
                                               BackendKind backend, const std::string& scratch) {
  if (n < 4) throw Error("bench step: --grid must be at least 4 (got " + std::to_string(n) + ")");
  GridGeometry g;
  g.nx = g.ny = n;
  g.ox = scene.lo_x;
  g.oy = scene.lo_y;
  g.hx = (scene.hi_x - scene.lo_x) / double(n - 1);
  g.hy = (scene.hi_y - scene.lo_y) / double(n - 1);
  const double end = scene.t0 + double(scene.steps) * scene.dt;
  EngineSetup setup;
  setup.backend = backend;
  if (field == "grid") return make_engine(scene, GridSeries::steady(g, vortex_frame(g, scene, scene.t0)), MPI_COMM_SELF, setup);
  if (field == "grid-series") {
    std::vector<GridFrame> frames;
    frames.push_back(vortex_frame(g, scene, scene.t0));
    frames.push_back(vortex_frame(g, scene, end));
    return make_engine(scene, GridSeries::in_memory(g, {scene.t0, end}, std::move(frames)), MPI_COMM_SELF, setup);
  }
  // grid-files: a frame every 10 steps, from disk.
  const double every = 10 * scene.dt;
  std::vector<double> times;
  std::vector<std::string> files;
  for (int k = 0; scene.t0 + double(k - 1) * every < end; ++k) {
    const double t = scene.t0 + double(k) * every;
    char name[32];
    std::snprintf(name, sizeof name, "f%04d.vti", k);
    write_vti(scratch + "/" + name, g, vortex_frame(g, scene, t));
    times.push_back(t);
    files.push_back(name);
  }
  write_pvd(scratch + "/series.pvd", times, files);
  return make_engine(scene, read_grid_series(scratch + "/series.pvd"), MPI_COMM_SELF, setup);
}

}  // namespace drift::app
