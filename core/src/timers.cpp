#include "drift/timers.hpp"

#include <mpi.h>

#include <cstdio>
#include <cstdlib>

namespace drift {

const char* phase_name(Phase p) {
  // In the order of the enum.
  static constexpr const char* names[] = {
      "integrate",      "pack",           "transfer",        "mpi",   "unpack", "resort", "balance_histogram",
      "balance_reduce", "balance_search", "balance_migrate", "output"};
  static_assert(sizeof(names) / sizeof(names[0]) == kPhaseCount, "a name for every phase");
  const int i = int(p);
  return i >= 0 && i < kPhaseCount ? names[i] : "?";
}

double trace_threshold() {
  static const double t = [] {
    const char* v = std::getenv("DRIFT_TRACE");
    if (!v || !*v) return -1.0;
    char* end = nullptr;
    const double s = std::strtod(v, &end);
    return end != v && s >= 0 ? s : 0.0;  // set but not a number: every span
  }();
  return t;
}

namespace {
/// This process's rank in MPI_COMM_WORLD (0 outside MPI_Init and MPI_Finalize).
int world_rank() {
  int init = 0, fin = 0, r = 0;
  MPI_Initialized(&init);
  MPI_Finalized(&fin);
  if (init && !fin) MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}
}  // namespace

void trace(const char* prefix, const char* name, double seconds, std::size_t bytes) {
  const double t = trace_threshold();
  if (t < 0 || seconds < t) return;
  if (bytes)
    std::fprintf(stderr, "drift trace: rank %d: %s%s, %.1f MB: %.3f ms\n", world_rank(), prefix, name,
                 1e-6 * double(bytes), 1e3 * seconds);
  else
    std::fprintf(stderr, "drift trace: rank %d: %s%s: %.3f ms\n", world_rank(), prefix, name, 1e3 * seconds);
}

}  // namespace drift
