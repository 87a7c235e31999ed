// Particle snapshots in one H5Part file (parallel HDF5) with an XDMF sidecar, both
// opened by ParaView. docs/OUTPUT.md documents the layout:
//   OUT/particles.h5part   /Step#k (k = 0, 1, ...) with datasets x, y (float64), id
//                          (uint64), z (zeros, for ParaView's H5Part reader), attributes
//                          TimeValue (t) and Step (the run's step)
//   OUT/particles.xdmf2    a temporal collection of polyvertex grids over those datasets
//                          (XDMF 2; the extension makes ParaView pick its XDMF 2 reader)
#pragma once

#include <mpi.h>

#include <cstdint>
#include <string>
#include <vector>

#include "drift/engine.hpp"

namespace drift {

class SnapshotSeries {
 public:
  /// Opens the series in `out_dir` (collective over the engine's ranks). A fresh run
  /// (`restart_step` < 0) starts a new file; a restart keeps the snapshots up to its
  /// step and drops later ones (written after the checkpoint it continues from).
  /// Throws drift::Error (exit code 3) when the file cannot be created or read.
  SnapshotSeries(MPI_Comm comm, const std::string& out_dir, std::int64_t restart_step = -1);

  /// Appends the engine's particles as the next step group and rewrites the XDMF
  /// sidecar (collective). Throws drift::Error (exit code 3) on every rank on failure.
  void write(const Engine& engine);

  std::size_t size() const { return steps_.size(); }
  const std::string& path() const { return h5_; }

 private:
  struct Entry {
    std::int64_t step;
    double t;
    std::uint64_t count;
  };
  void write_xdmf() const;

  MPI_Comm comm_;
  std::string h5_, xmf_;
  std::vector<Entry> steps_;
  std::vector<std::string> attributes_;  ///< the particles' attribute datasets of every step
};

}  // namespace drift
