// The slice-grid load balancer (paper §5): per-cell particle counts along an
// axis, cuts placed where the cumulative count reaches the even share, the
// cell holding a cut refined recursively until the cut is within tolerance.
// The balancer only decides: it returns a new SliceGrid, and the particles then
// move with the ordinary exchange.
#pragma once

#include <cstdint>
#include <vector>

#include "drift/slice_grid.hpp"

namespace drift {

/// off: never. every: every N steps. threshold: when a rank deviates from the even share
/// by more than the threshold (eq. 28). auto: when the time lost to imbalance since the
/// last balance exceeds what the last balance cost (see AutoBalanceRule).
enum class BalanceMode { off, every, threshold, auto_ };

/// How the per-cell counts are taken on the device (histogram.hpp): per-block or
/// per-thread private counts, global atomics, or the paper's table reduction.
enum class HistogramMethod { privatized, atomic, reduction };

/// What a balance evens out: the particles per rank (count), or the work, each rank's
/// particles weighted by the advance time per particle it measured since the last
/// balance (time: for runs whose particles cost unequal work, such as rk45's sub-steps).
enum class BalanceWeight { count, time };

/// The auto trigger, a ski-rental rule: a step whose slowest rank holds max particles
/// where mean would do loses (1 - mean/max) of its time; once the losses accumulated
/// since the last balance exceed the measured cost of that balance, balancing pays, and
/// the rule never spends more than twice what an oracle would.
class AutoBalanceRule {
 public:
  /// Records one step of `seconds` (the slowest rank's) at the given load; true when due.
  bool record(double seconds, double max_over_mean) {
    if (max_over_mean > 1) lost_ += seconds * (1 - 1 / max_over_mean);
    return lost_ > cost_;
  }
  /// Records a balance that took `seconds`.
  void balanced(double seconds) {
    cost_ = seconds;
    lost_ = 0;
  }
  /// Continues the account of a saved run (a restart).
  void restore(double lost, double cost) {
    lost_ = lost;
    cost_ = cost;
  }
  double lost() const { return lost_; }
  double cost() const { return cost_; }

 private:
  double lost_ = 0, cost_ = 0;
};

struct BalanceOptions {
  BalanceMode mode = BalanceMode::off;
  int every = 1;  ///< every: steps between balances
  double threshold =
      0.2;  ///< threshold: balance when a rank deviates more than this from the even share (eq. 28)
  double tolerance = 0.01;  ///< a cut is final when its count error is below tolerance x the even share
  int cells = 256;          ///< cells per histogram pass
  int max_levels = 8;       ///< refinement passes per cut
  double min_width = 1e-6;  ///< the narrowest subdomain, as a fraction of the domain's side
  HistogramMethod histogram = HistogramMethod::privatized;
  BalanceWeight weight = BalanceWeight::count;
};

/// One axis's cut problem: intervals (disjoint, sorted within a group) each split into `cells`.
struct CutSearch {
  /// Per cut k: the interval being refined and the particles to its left in the group.
  struct Cut {
    int group;
    double target;        ///< particles that should lie left of the cut (within the group)
    double lo, hi;        ///< the interval that holds the cut
    std::uint64_t below;  ///< particles of the group left of lo
    double value;         ///< the cut, once final
    bool done;
  };
  std::vector<Cut> cuts;
  int cells;
};

/// Starts a search for `parts[g]` equal parts of group g over [lo, hi), given the group totals.
CutSearch start_cut_search(const std::vector<std::uint64_t>& totals, const std::vector<int>& parts, double lo,
                           double hi, int cells);

/// Applies one level of counts (cuts.size() x cells, for the open cuts' intervals) to the search:
/// a cut whose interval is narrow enough, or whose best edge is within `tol_count`, becomes final;
/// the others narrow to the cell holding their target. Returns true while any cut is open.
bool refine_cuts(CutSearch& s, const std::vector<std::uint64_t>& counts, double tol_count, double min_width,
                 bool last_level);

/// Orders the cuts of each group of `parts` and keeps them `min_width` apart inside [lo, hi].
std::vector<double> separate_cuts(const std::vector<double>& cuts, int parts, double lo, double hi,
                                  double min_width);

}  // namespace drift
