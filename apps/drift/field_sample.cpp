// `drift field sample` (field_sample.hpp).
#include "field_sample.hpp"

#include <cstdio>
#include <filesystem>

#include "drift/checkpoint.hpp"
#include "drift/engine.hpp"
#include "drift/error.hpp"
#include "drift/grid.hpp"
#include "drift/scene.hpp"

namespace drift::app {

std::string sample_field(const FieldSampleArgs& a) {
  namespace fs = std::filesystem;
  if (a.nx < 2 || a.ny < 2)
    throw Error("field sample: --nx and --ny must be at least 2 (got " + std::to_string(a.nx) + " x " +
                std::to_string(a.ny) + ")");
  if (a.frames < 1) throw Error("field sample: --frames must be at least 1");
  if (a.frames > 1 && !(a.every > 0))
    throw Error("field sample: --frames " + std::to_string(a.frames) + " needs --every (the time between frames, > 0)");
  const std::string ext = fs::path(a.out).extension().string();
  if (ext != ".vti" && ext != ".vtkhdf" && ext != ".hdf" && ext != ".pvd")
    throw Error("field sample: --out must name a .vti or .vtkhdf file (one frame) or a .pvd file (a series; got '" +
                a.out + "')");
  if (ext != ".pvd" && a.frames > 1)
    throw Error("field sample: " + std::to_string(a.frames) + " frames need a .pvd file for --out (got '" + a.out + "')");
  const bool hdf = ext == ".vtkhdf" || ext == ".hdf" || (ext == ".pvd" && a.format == "vtkhdf");
  if (hdf && !hdf5_built())
    throw Error("field sample: .vtkhdf files need drift built with HDF5 (configure where parallel HDF5 is found: "
                "Debian's libhdf5-openmpi-dev); write .vti instead");
  const auto write = [hdf](const std::string& path, const GridGeometry& g, const GridFrame& frame) {
    if (hdf)
      write_vtkhdf(path, g, frame);
    else
      write_vti(path, g, frame);
  };
  std::vector<std::string> sets = a.sets;
  sets.push_back("particles.count=1");  // the engine is only asked for its field
  const Scene scene = load_scene(a.scene_path, sets);
  EngineSetup setup;
  setup.backend = BackendKind::omp;
  const std::unique_ptr<Engine> engine = make_engine(scene, MPI_COMM_SELF, setup);

  GridGeometry g;
  g.nx = a.nx;
  g.ny = a.ny;
  g.ox = scene.lo_x;
  g.oy = scene.lo_y;
  g.hx = (scene.hi_x - scene.lo_x) / double(a.nx - 1);
  g.hy = (scene.hi_y - scene.lo_y) / double(a.ny - 1);
  std::vector<double> x(g.nodes()), y(g.nodes());
  for (std::int64_t j = 0; j < g.ny; ++j)
    for (std::int64_t i = 0; i < g.nx; ++i) {
      const std::size_t k = std::size_t(j * g.nx + i);
      // The last node exactly on domain.hi (a periodic domain's last column repeats the first).
      x[k] = i + 1 == g.nx ? scene.hi_x : g.ox + double(i) * g.hx;
      y[k] = j + 1 == g.ny ? scene.hi_y : g.oy + double(j) * g.hy;
    }
  const fs::path out(a.out);
  if (!out.parent_path().empty()) fs::create_directories(out.parent_path());
  std::vector<double> times;
  std::vector<std::string> files;
  for (long long f = 0; f < a.frames; ++f) {
    const double t = scene.t0 + double(f) * a.every;
    GridFrame frame;
    engine->sample_velocity(x, y, t, &frame.u, &frame.v);
    if (ext != ".pvd") {
      write(a.out, g, frame);
    } else {
      char name[64];
      std::snprintf(name, sizeof name, "_%04lld.%s", f, hdf ? "vtkhdf" : "vti");
      const std::string file = out.stem().string() + name;
      write((out.parent_path() / file).string(), g, frame);
      times.push_back(t);
      files.push_back(file);
    }
  }
  if (ext == ".pvd") write_pvd(a.out, times, files);
  return scene.field_type;
}

int field_sample(MPI_Comm comm, const FieldSampleArgs& a) {
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  int code = 0;
  if (rank == 0) {
    try {
      const std::string type = sample_field(a);
      std::fprintf(stderr, "drift: wrote %s: field.type = \"%s\" on %lld x %lld nodes, %lld frame(s)\n",
                   a.out.c_str(), type.c_str(), a.nx, a.ny, a.frames);
    } catch (const Error& e) {
      std::fprintf(stderr, "drift: error: %s\n", e.what());
      code = e.exit_code();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "drift: error: %s\n", e.what());
      code = 3;
    }
  }
  MPI_Bcast(&code, 1, MPI_INT, 0, comm);
  return code;
}

}  // namespace drift::app
