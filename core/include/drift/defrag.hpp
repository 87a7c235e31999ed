// When to remove the holes that leavers leave behind (paper §2.2, §4).
//
// compact:  holes are removed at every exchange (a stable partition).
// interval: holes stay, arrivals are appended, and the store is re-sorted every
//           `sort_interval` steps.
// auto:     as interval, with the interval of the paper's cost model. Without a
//           re-sort, step i after the last one costs T_i = alpha (N0 + i gamma dN),
//           so the accumulated time is Tsum(m) = A + (A + B) m + B m^2 (eqs. 7-14).
//           A and B are fitted by least squares to the measured accumulated time
//           since the last re-sort, Tsort is the measured time of that re-sort, and
//           the next interval is S_opt = sqrt((A + Tsort) / B) (eqs. 18-19), re-fitted
//           after every re-sort.
// With interval and auto the engine also re-sorts once the holes outnumber the live
// particles, whatever the interval: the model sees only time, and a run whose B is
// zero within noise (an H100: S_opt clamped to 100,000) would otherwise grow its store
// by every step's leavers.
#pragma once

#include <cstdint>
#include <vector>

namespace drift {

enum class DefragMode { compact, interval, auto_ };

/// The order a re-sort leaves the live particles in (memory.order): as they were
/// (`slots`), or by cell of a grid over the rank's subdomain (`cells`: ParticleStore::
/// sort_by_cell), so that the particles near an edge, which leave, lie in runs of slots;
/// `auto_`: cells where particles can leave (several ranks), slots on one rank, where no
/// particle ever leaves and the sort would buy nothing.
enum class MemoryOrder { slots, cells, auto_ };

/// The order `o` gives on a communicator of `ranks` ranks (auto_ resolved).
inline MemoryOrder resolve_order(MemoryOrder o, int ranks) {
  if (o != MemoryOrder::auto_) return o;
  return ranks > 1 ? MemoryOrder::cells : MemoryOrder::slots;
}

/// The least-squares fit of Tsum(m) = A (1 + m) + B (m + m^2) to accumulated_seconds[m],
/// the time of steps 0..m after a re-sort.
struct ResortFit {
  double A = 0, B = 0;
  bool ok = false;  ///< false with fewer than 3 samples or a singular system
};
ResortFit fit_resort_model(const std::vector<double>& accumulated_seconds);

/// S_opt = sqrt((A + Tsort) / B), clamped to [min_interval, max_interval]; max_interval when B <= 0.
double optimal_interval(double A, double B, double tsort, double min_interval, double max_interval);

/// Decides, step by step, whether the store is re-sorted now.
class ResortScheduler {
 public:
  ResortScheduler(DefragMode mode, int interval, int min_interval = 4, int max_interval = 100000);

  DefragMode mode() const { return mode_; }
  /// Records the time of one step (without re-sorting).
  void record_step(double seconds);
  /// True when the store should be re-sorted after this step.
  bool due() const;
  /// Records a re-sort of `seconds`; in auto mode re-fits the model and sets the next interval.
  void record_sort(double seconds);

  int interval() const { return interval_; }
  /// Continues with the interval a saved run had reached (a restart).
  void restore(int interval) { interval_ = interval; }
  const ResortFit& last_fit() const { return fit_; }
  double last_tsort() const { return tsort_; }
  double last_optimum() const { return s_opt_; }
  std::int64_t sorts() const { return sorts_; }

 private:
  DefragMode mode_;
  int interval_, min_interval_, max_interval_;
  std::vector<double> accumulated_;  // Tsum(m), m = 0.. steps since the last re-sort
  ResortFit fit_;
  double tsort_ = 0, s_opt_ = 0;
  std::int64_t sorts_ = 0;
};

}  // namespace drift
