// `drift paraview OUT`: a ParaView Python script, OUT/open_in_paraview.py, that opens a run's
// particles, its decomposition and its velocity field over time, coloured as drift's
// frames are. `drift run` writes it too when the run writes H5Part or PVTU outputs.
#pragma once

#include <string>

namespace drift::app {

struct ParaviewArgs {
  std::string out;  ///< the run's output directory
};

/// Writes OUT/open_in_paraview.py, and for a field given by a formula its samples
/// (OUT/field/field.pvd and its .vti frames) at the run's output times. Returns the script's path. Throws
/// drift::Error: exit code 2 when OUT holds no run with particle outputs, 3 on a write error.
std::string write_paraview_script(const std::string& out);

/// The command: prints how to open the script; returns the exit code.
int paraview(const ParaviewArgs& a);

}  // namespace drift::app
