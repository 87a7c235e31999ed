// Bring your own particles: rows "id,x,y" of a CSV file (a header line is skipped) read on
// rank 0, advected in the paper's vortex for half a period, written as H5Part snapshots
// (ParaView opens OUT/particles.xdmf2) and as OUT/final.csv.
//   csv_particles PARTICLES.csv OUT
#include <mpi.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "drift/drift.hpp"

namespace {

/// The particles of the file; throws drift::Error naming the line that is not "id,x,y".
drift::InitialParticles read_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw drift::Error("cannot read '" + path + "'");
  drift::InitialParticles p;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (line.empty() || (n == 1 && line.rfind("id", 0) == 0)) continue;
    std::istringstream row(line);
    unsigned long long id = 0;
    double x = 0, y = 0;
    char c1 = 0, c2 = 0;
    if (!(row >> id >> c1 >> x >> c2 >> y) || c1 != ',' || c2 != ',')
      throw drift::Error(path + ":" + std::to_string(n) + ": expected id,x,y");
    p.id.push_back(id);
    p.x.push_back(x);
    p.y.push_back(y);
  }
  return p;
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  int code = 0;
  try {
    if (argc < 3) throw drift::Error("usage: csv_particles PARTICLES.csv OUT");
    const std::string out = argv[2];
    // Rank 0 reads the file and gives all the particles; the others give none. Every rank
    // needs the count for the scene.
    drift::InitialParticles mine;
    std::string err;
    if (rank == 0) try {
        mine = read_csv(argv[1]);
      } catch (const drift::Error& e) {
        err = e.what();
      }
    long long n = (long long)mine.size(), bad = err.empty() ? 0 : 1;
    MPI_Bcast(&n, 1, MPI_LONG_LONG, 0, MPI_COMM_WORLD);
    MPI_Bcast(&bad, 1, MPI_LONG_LONG, 0, MPI_COMM_WORLD);
    if (bad) throw drift::Error(rank == 0 ? err : "rank 0 could not read the particles");

    const drift::Scene scene = drift::SceneBuilder("csv_particles")
                                   .set("field.type", "vortex")
                                   .set("particles.count", n)
                                   .set("time.dt", 0.01)
                                   .set("time.steps", 400)  // t = 4: half the vortex's period
                                   .build();
    drift::EngineSetup setup;
    setup.particles = &mine;
    auto engine = drift::make_engine(scene, MPI_COMM_WORLD, setup);
    if (rank == 0) drift::prepare_output_dir(out);
    MPI_Barrier(MPI_COMM_WORLD);
#ifdef DRIFT_HAVE_HDF5
    drift::SnapshotSeries snapshots(MPI_COMM_WORLD, out);
    snapshots.write(*engine);
#endif
    for (int k = 0; k < 4; ++k) {
      engine->advance(100);
#ifdef DRIFT_HAVE_HDF5
      snapshots.write(*engine);
#endif
    }
    const drift::ParticleData all = engine->gather_particles(0);
    if (rank == 0) {
      drift::write_particles_csv(out + "/final.csv", all);
      std::printf("csv_particles: %zu particles from %s, %lld steps on %d rank(s); wrote %s/\n", all.size(), argv[1],
                  (long long)engine->step(), engine->nranks(), out.c_str());
    }
  } catch (const drift::Error& e) {
    if (rank == 0) std::fprintf(stderr, "csv_particles: error: %s\n", e.what());
    code = e.exit_code();
  }
  MPI_Finalize();
  return code;
}
