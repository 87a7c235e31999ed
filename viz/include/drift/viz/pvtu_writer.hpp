// ParaView output every output.pvtu_every steps (VTK XML, appended binary,
// zlib-compressed, 64-bit headers):
//   OUT/pvtu/particles_<step>.pvtu + particles_<step>_<k>.vtu   one piece per rank
//       that holds particles (VTK_VERTEX cells; point arrays id, rank, velocity),
//       written by VTK's parallel writer over a vtkMPIController on those ranks
//   OUT/pvtu/decomposition_<step>.vtu   one quad per subdomain (cell arrays rank,
//       count, load = count / even share), written by rank 0
//   OUT/particles.pvd   the time series of both (part 0 particles, part 1 the
//       decomposition), rewritten atomically after each output
#pragma once

#include <mpi.h>

#include <cstdint>
#include <string>
#include <vector>

#include "drift/engine.hpp"

namespace drift::viz {

class PvtuSeries {
 public:
  /// Creates OUT/pvtu on rank 0 (collective); throws drift::Error (exit code 3) when it cannot.
  /// A restart (`restart_step` >= 0) keeps the entries of OUT/particles.pvd before its step,
  /// so that the series stays one history, as the H5Part series does.
  PvtuSeries(MPI_Comm comm, const std::string& out_dir, std::int64_t restart_step = -1);
  /// Writes the engine's particles and decomposition at its current step (collective).
  /// Throws drift::Error (exit code 3) on every rank when a file cannot be written.
  void write(const Engine& engine);

 private:
  MPI_Comm comm_;
  std::string out_, dir_;
  struct Entry {
    double t;
    std::string particles, decomposition;  ///< relative to OUT
  };
  std::vector<Entry> entries_;
  static std::vector<Entry> entries_before(const std::string& pvd, std::int64_t step);
};

}  // namespace drift::viz
