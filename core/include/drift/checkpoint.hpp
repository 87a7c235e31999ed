// Checkpoints (parallel HDF5): everything a run needs to continue bit for bit, on
// the same or another number of ranks. docs/OUTPUT.md documents the layout.
//
// A checkpoint is one file, OUT/checkpoints/checkpoint_<step>.h5. Every rank writes
// its particles as a slab of the global 1-D datasets /particles/{id,x,y[,cx,cy]} and
// the carried columns /particles/{release_step,x0,y0} the scene's attributes need
// (collective writes at offsets from MPI_Exscan); each dataset carries a checksum.
// The root group holds the format, its version, the step, t, the resolved scene, the
// slice grid and the schedulers' state; the attribute `complete` is written last.
// The file is written under "<name>.tmp", flushed and fsync'ed, then renamed, and
// only then are checkpoints beyond checkpoint.keep removed: the last good checkpoint
// is never touched before the new one is complete.
#pragma once

#include <mpi.h>

#include <cstdint>
#include <string>

#include "drift/engine.hpp"
#include "drift/scene.hpp"

namespace drift {

/// The version of the checkpoint layout this build writes and reads.
/// (Version 2 adds the header's checksum, version 3 the load history's particle counts;
/// older files are read without them.)
constexpr std::int64_t kCheckpointFormatVersion = 3;

/// Whether this build has parallel HDF5 (checkpoints and snapshots).
bool hdf5_built();
/// The HDF5 library's version ("" without HDF5).
std::string hdf5_version();

/// Writes the engine's state into `dir` (created if missing) and keeps the newest
/// `keep` complete checkpoints there (collective). Returns the path written. Throws
/// drift::Error (exit code 3) on every rank when any rank fails; the previous
/// checkpoints are then untouched and the temporary file is removed.
std::string write_checkpoint(const Engine& engine, const std::string& dir, int keep);

/// A checkpoint read back for a restart.
struct Restart {
  std::string path;         ///< the file used
  EngineState state;        ///< this rank's share of the particles, and the rest
  std::uint64_t count = 0;  ///< particles in the checkpoint
  int saved_ranks = 0;      ///< ranks of the run that wrote it
};

/// Reads the checkpoint at `path`, or the newest one of a directory that verifies (the
/// ones skipped, and why, on stderr), and checks it against `scene` (collective). Each rank gets an even share
/// of the particles; Engine construction moves them to their owners. Throws
/// drift::Error (exit code 2), naming the file and the reason, for anything that is
/// not a complete checkpoint of this format with intact checksums (of the particles and
/// of the header: step, count, scene, grid, load history) written for a scene with the same
/// trajectories (restart_mismatches).
Restart read_checkpoint(const std::string& path, const Scene& scene, MPI_Comm comm);

/// The checkpoint files of `dir`, newest step first (name pattern only; not opened).
std::vector<std::string> list_checkpoints(const std::string& dir);

}  // namespace drift
