// `drift chart KIND INPUT`: PNG charts drawn with VTK (drift::viz) from the CSVs and the
// JSON that drift writes.
#pragma once

#include <mpi.h>

#include <string>
#include <vector>

#ifdef DRIFT_HAVE_VIZ
#include "drift/viz/charts.hpp"
#endif

namespace drift::app {

struct ChartArgs {
  std::string kind;   ///< balance, accuracy, histogram, step or csv
  std::string input;  ///< a run's directory or a CSV
  std::string scene = "vortex";
  std::string against = "cost";
  std::vector<std::string> plans;  ///< chart accuracy: drift plan --json files whose picks it marks
  std::string png;
  double baseline = 0;
#ifdef DRIFT_HAVE_VIZ
  drift::viz::CsvChart csv;  ///< drift chart csv
#else
  struct {
    std::string x;
    std::vector<std::string> y, group, where, rename;
    bool log_x = false, log_y = false;
    std::string title, x_label, y_label;
  } csv;
#endif
};

/// Draws the chart on rank 0 (a display as frames get it); returns the exit code: 2 for
/// bad input or a build without VTK, 3 when the PNG cannot be written.
int chart(MPI_Comm comm, const ChartArgs& a);

}  // namespace drift::app
