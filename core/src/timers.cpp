#include "drift/timers.hpp"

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

}  // namespace drift
