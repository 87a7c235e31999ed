// `drift bench`: micro-benchmarks of the library's kernels on one rank.
#pragma once

#include <mpi.h>

#include <cstddef>
#include <string>
#include <vector>

namespace drift::app {

struct HistogramBenchArgs {
  std::size_t particles = 16777216;  ///< the paper's Fig. 16 size
  std::vector<int> cells = {10, 1024};
  int reps = 10;
  std::string backend = "auto";
  std::string json;  ///< write the results here too (empty = no file)
};

struct StepBenchArgs {
  std::vector<double> particles = {1e6, 1e7, 1e8};
  std::vector<std::string> precisions = {"float64", "float32"};
  int steps = 50;
  int fused = 1;  ///< migration.exchange_every: steps per launch
  std::string backend = "auto";
  std::string json;
};

/// Runs the RK4 vortex on rank 0 alone for each size and precision and prints the
/// particle-steps/s overall and by phase, with the advance's memory traffic as a
/// fraction of the copy bandwidth measured in the same run. Returns the exit code.
int bench_step(MPI_Comm comm, const StepBenchArgs& a);

/// Times every histogram method for each cell count on rank 0 and prints a table
/// (paper Fig. 16). Returns the exit code.
int bench_histogram(MPI_Comm comm, const HistogramBenchArgs& a);

}  // namespace drift::app
