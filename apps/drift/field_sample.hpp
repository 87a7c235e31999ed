// `drift field sample SCENE`: a scene's field (built-in or gridded) sampled at the nodes of
// a grid over the domain, written as VTK ImageData (.vti, or .vtkhdf with HDF5) or a
// ParaView series (.pvd of such files), which a gridded field (field.type = "grid") reads
// back.
#pragma once

#include <mpi.h>

#include <string>
#include <vector>

namespace drift::app {

struct FieldSampleArgs {
  std::string scene_path;
  std::vector<std::string> sets;
  long long nx = 0, ny = 0;  ///< nodes on x and y, over [domain.lo, domain.hi] (both ends)
  long long frames = 1;      ///< frames at time.t0, t0 + every, ...
  double every = 0;          ///< time between frames (needed with frames > 1)
  std::string out;           ///< a .vti or .vtkhdf (one frame), or a .pvd (its frames beside it)
  std::string format = "vti";  ///< the frame files of a .pvd: "vti" or "vtkhdf"
};

/// Writes the samples (on the calling process) and returns the scene's field.type; throws
/// drift::Error (exit code 2 for bad arguments or scene, 3 when a file cannot be written).
std::string sample_field(const FieldSampleArgs& a);

/// The command: writes the samples on rank 0. Returns the exit code: 2 for bad arguments or scene, 3 when
/// a file cannot be written.
int field_sample(MPI_Comm comm, const FieldSampleArgs& a);

}  // namespace drift::app
