#include "drift/timers.hpp"

namespace drift {

const char* phase_name(Phase p) {
  switch (p) {
    case Phase::integrate:
      return "integrate";
    case Phase::pack:
      return "pack";
    case Phase::transfer:
      return "transfer";
    case Phase::mpi:
      return "mpi";
    case Phase::unpack:
      return "unpack";
    case Phase::resort:
      return "resort";
    case Phase::balance_histogram:
      return "balance_histogram";
    case Phase::balance_reduce:
      return "balance_reduce";
    case Phase::balance_search:
      return "balance_search";
    case Phase::balance_migrate:
      return "balance_migrate";
    case Phase::output:
      return "output";
    default:
      return "?";
  }
}

}  // namespace drift
