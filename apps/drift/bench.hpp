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

/// Times every histogram method for each cell count on rank 0 and prints a table
/// (paper Fig. 16). Returns the exit code.
int bench_histogram(MPI_Comm comm, const HistogramBenchArgs& a);

}  // namespace drift::app
