// Per-cell particle counts along one axis, for the balancer (paper §5.2).
// Each open cut has an interval split into `cells` equal cells; a particle adds
// one to the cell that holds its coordinate in each interval of its group (the
// slice-grid column it falls in, for the y pass). Written once with atomic
// increments for both backends.
#pragma once

#include <cstdint>

#include "drift/macros.hpp"
#include "drift/particles.hpp"
#include "drift/slice_grid.hpp"

namespace drift {

DRIFT_INLINE void atomic_increment(unsigned long long* p) {
#if defined(__CUDA_ARCH__)
  atomicAdd(p, 1ull);
#else
  __atomic_fetch_add(p, 1ull, __ATOMIC_RELAXED);
#endif
}

template <class Real>
struct IntervalHistogramKernel {
  const Real *x, *y;
  const int* dest;
  int axis;                  ///< 0: count x, 1: count y
  const double* group_cuts;  ///< ngroups + 1 x-cuts grouping the particles (the columns)
  int ngroups;
  const int* first;       ///< the intervals of group g are [first[g], first[g+1])
  const double *lo, *hi;  ///< per interval; lo == hi for a cut already final
  double top;             ///< the domain's upper edge on this axis (belongs to the last cell)
  int cells;
  unsigned long long* counts;  ///< intervals x cells

  DRIFT_INLINE void operator()(std::size_t i) const {
    if (dest[i] == kHole) return;
    const double px = double(x[i]);
    const int g = ngroups > 1 ? SliceGridView::count_le(group_cuts + 1, ngroups - 1, px) : 0;
    const double v = axis == 0 ? px : double(y[i]);
    for (int j = first[g]; j < first[g + 1]; ++j) {
      const double a = lo[j], b = hi[j];
      if (!(a < b) || v < a || v > b || (v == b && b != top)) continue;
      int c = int((v - a) / (b - a) * cells);
      c = c < 0 ? 0 : (c >= cells ? cells - 1 : c);
      atomic_increment(counts + std::size_t(j) * cells + c);
    }
  }
};

}  // namespace drift
