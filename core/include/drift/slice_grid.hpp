// The slice-grid decomposition (paper §5.3): px columns separated by x-cuts,
// and inside each column its own py rows separated by y-cuts. Rank r owns
// column r / py, row r % py. The grid is small and replicated on every rank.
#pragma once

#include <vector>

#include "drift/domain.hpp"
#include "drift/macros.hpp"

namespace drift {

/// Device-copyable view of a SliceGrid: raw pointers to its cut arrays.
struct SliceGridView {
  const double* xcuts;  ///< px + 1 values, xcuts[0] = domain lo, xcuts[px] = domain hi
  const double* ycuts;  ///< px * (py + 1) values, column c at [c*(py+1), (c+1)*(py+1))
  int px, py;

  /// Number of the n sorted values c[0..n) that are <= v. Branch-free, with a number of
  /// halvings that depends on n only: the same path for every particle, which keeps a GPU
  /// warp together and lets the host compiler vectorise the owner lookup across particles.
  DRIFT_INLINE static int count_le(const double* c, int n, double v) {
    if (n <= 0) return 0;
    int base = 0;  // c[0..base) are <= v; the answer lies in [base, base + len]
    for (int len = n; len > 1;) {
      const int half = len >> 1;
      base = c[base + half - 1] <= v ? base + half : base;
      len -= half;
    }
    return base + (c[base] <= v ? 1 : 0);
  }

  /// Rank owning the point (x, y). A point on a cut belongs to the cell above it;
  /// points outside the domain go to the nearest cell.
  DRIFT_INLINE int owner(double x, double y) const {
    const int col = count_le(xcuts + 1, px - 1, x);
    const int row = count_le(ycuts + col * (py + 1) + 1, py - 1, y);
    return col * py + row;
  }

  /// Whether the grid has at most two columns and two rows in each (up to 4 ranks): then
  /// `owner_small` finds the owner without a loop, which the host vectorises.
  DRIFT_INLINE bool small() const { return px <= 2 && py <= 2; }
  /// owner(x, y) for a small() grid: each search is at most one comparison.
  DRIFT_INLINE int owner_small(double x, double y) const {
    const int col = px == 2 && xcuts[1] <= x ? 1 : 0;
    const int row = py == 2 && ycuts[col * (py + 1) + 1] <= y ? 1 : 0;
    return col * py + row;
  }
};

/// Host-side slice grid: owns the cuts; copied to each backend's memory for lookups.
class SliceGrid {
 public:
  /// The equal split of the box into px x py cells.
  SliceGrid(int px, int py, const Box& domain);
  /// A general slice grid; throws drift::Error unless the cuts are sized and ordered.
  SliceGrid(int px, int py, std::vector<double> xcuts, std::vector<double> ycuts);

  int px() const { return px_; }
  int py() const { return py_; }
  int size() const { return px_ * py_; }
  const std::vector<double>& xcuts() const { return xcuts_; }
  const std::vector<double>& ycuts() const { return ycuts_; }
  int column_of(int rank) const { return rank / py_; }
  int row_of(int rank) const { return rank % py_; }
  /// The subdomain of a rank.
  Box subdomain(int rank) const;
  /// Owner lookup on the host (the same code the kernels run).
  int owner(double x, double y) const { return view().owner(x, y); }
  /// A view over the host arrays (valid while this object lives and is unchanged).
  SliceGridView view() const { return {xcuts_.data(), ycuts_.data(), px_, py_}; }

  bool operator==(const SliceGrid& o) const {
    return px_ == o.px_ && py_ == o.py_ && xcuts_ == o.xcuts_ && ycuts_ == o.ycuts_;
  }

 private:
  int px_, py_;
  std::vector<double> xcuts_, ycuts_;
};

/// Rank layout px x py for `nranks` ranks: the factor pair whose cells are closest to
/// square for a domain of the given aspect (width / height); ties go to fewer columns.
/// `want_px` / `want_py` > 0 pin a factor; a layout that does not multiply to nranks
/// throws drift::Error naming the keys.
struct Layout {
  int px, py;
};
Layout choose_layout(int nranks, double aspect, int want_px = 0, int want_py = 0);

/// A run's first grid (decomposition.*): the layout of choose_layout, whose px is fixed
/// by `x_cuts` (the px - 1 interior x-cuts, increasing, inside the box) when given and
/// py by `y_cuts` (every column's py - 1 interior y-cuts); cells of equal size along an
/// axis without cuts. A layout the cuts fix that does not fit nranks throws drift::Error
/// naming the keys.
SliceGrid first_grid(int nranks, const Box& domain, int want_px, int want_py, const std::vector<double>& x_cuts,
                     const std::vector<double>& y_cuts);

}  // namespace drift
