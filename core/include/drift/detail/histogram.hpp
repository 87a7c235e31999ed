// Per-cell particle counts along one axis, for the balancer (paper §5.2).
//
// A bin map says, for particle i, which bins it counts in (a particle may count
// in several: the balancer refines several cut intervals in one pass). Each
// backend counts a bin map with one of three methods (Backend::histogram):
//   atomic      one increment per (particle, bin) on the global counts;
//   privatized  per-block counts in shared memory (CUDA) or per-thread counts
//               (OpenMP), merged once per block or thread;
//   reduction   the paper's method: a (bin x thread) table per block, each thread
//               counting in its own column without atomics, summed per bin by a
//               block reduction; per-block rows summed by a second pass.
// All three give the same counts; they differ in speed (bench: `drift bench histogram`).
#pragma once

#include <cstdint>

#include "drift/balance.hpp"
#include "drift/macros.hpp"
#include "drift/detail/particles.hpp"
#include "drift/slice_grid.hpp"

namespace drift {

DRIFT_INLINE void atomic_increment(unsigned long long* p) {
#if defined(__CUDA_ARCH__)
  atomicAdd(p, 1ull);
#else
  __atomic_fetch_add(p, 1ull, __ATOMIC_RELAXED);
#endif
}

/// The cell of v in `cells` equal cells over [a, b]; v == b counts in the last cell only
/// when b is the domain's upper edge `top`. Returns -1 when v is outside.
DRIFT_INLINE int cell_of(double v, double a, double b, double top, int cells) {
  if (!(a < b) || v < a || v > b || (v == b && b != top)) return -1;
  int c = int((v - a) / (b - a) * cells);
  return c < 0 ? 0 : (c >= cells ? cells - 1 : c);
}

/// The balancer's bin map: each open cut has an interval split into `cells` equal cells;
/// a particle counts in the cell holding its coordinate in each interval of its group
/// (the slice-grid column it falls in, for a y pass over several columns).
template <class Real>
struct IntervalBins {
  const Real *x, *y;
  const int* dest;
  int axis;                  ///< 0: count x, 1: count y
  const double* group_cuts;  ///< ngroups + 1 x-cuts grouping the particles (the columns)
  int ngroups;
  const int* first;       ///< the intervals of group g are [first[g], first[g+1])
  const double *lo, *hi;  ///< per interval; lo == hi for a cut already final
  double top;             ///< the domain's upper edge on this axis (belongs to the last cell)
  int cells;

  template <class Emit>
  DRIFT_INLINE void operator()(std::size_t i, Emit&& emit) const {
    // Every load first, a hole's too (its slot is in the arrays): they are then in flight
    // together, not one after another behind the hole test.
    const int owner = dest[i];
    const double px = double(x[i]);
    const double py = axis == 0 ? 0.0 : double(y[i]);
    if (owner == kHole) return;
    const int g = ngroups > 1 ? SliceGridView::count_le(group_cuts + 1, ngroups - 1, px) : 0;
    const double v = axis == 0 ? px : py;
    for (int j = first[g]; j < first[g + 1]; ++j) {
      const int c = cell_of(v, lo[j], hi[j], top, cells);
      if (c >= 0) emit(j * cells + c);
    }
  }
};

/// The micro-benchmark's bin map (paper Fig. 16): one coordinate, `cells` cells over [lo, hi].
struct UniformBins {
  const double* v;
  double lo, hi;
  int cells;
  template <class Emit>
  DRIFT_INLINE void operator()(std::size_t i, Emit&& emit) const {
    const int c = cell_of(v[i], lo, hi, hi, cells);
    if (c >= 0) emit(c);
  }
};

/// Adapts a bin map to thrust::for_each with atomic increments on the global counts.
template <class Bins>
struct AtomicHistogramKernel {
  Bins bins;
  unsigned long long* counts;
  DRIFT_INLINE void operator()(std::size_t i) const {
    unsigned long long* c = counts;
    bins(i, [c](int b) { atomic_increment(c + b); });
  }
};

}  // namespace drift
