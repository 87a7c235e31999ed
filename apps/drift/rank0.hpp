// Commands that work on rank 0 alone (benchmarks, plan): the other ranks return at
// once; a drift::Error becomes its message on stderr and its exit code.
#pragma once

#include <mpi.h>

#include <cstdio>
#include <functional>

#include "drift/error.hpp"

namespace drift::app {

inline int on_rank0(MPI_Comm comm, const std::function<int()>& fn) {
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  if (rank != 0) return 0;
  try {
    return fn();
  } catch (const Error& e) {
    std::fprintf(stderr, "drift: error: %s\n", e.what());
    return e.exit_code();
  }
}

/// Commands that run on every rank (a benchmark of the distributed engine): a
/// drift::Error, thrown on every rank alike, is reported once, by rank 0.
inline int on_every_rank(MPI_Comm comm, const std::function<int()>& fn) {
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  try {
    return fn();
  } catch (const Error& e) {
    if (rank == 0) std::fprintf(stderr, "drift: error: %s\n", e.what());
    return e.exit_code();
  }
}

}  // namespace drift::app
