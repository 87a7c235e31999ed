#include "drift/balance.hpp"

#include <algorithm>
#include <cmath>

namespace drift {

CutSearch start_cut_search(const std::vector<std::uint64_t>& totals, const std::vector<int>& parts, double lo,
                           double hi, int cells) {
  CutSearch s;
  s.cells = cells;
  for (std::size_t g = 0; g < totals.size(); ++g)
    for (int k = 1; k < parts[g]; ++k)
      s.cuts.push_back({int(g), double(totals[g]) * k / parts[g], lo, hi, 0, 0.0, false});
  return s;
}

bool refine_cuts(CutSearch& s, const std::vector<std::uint64_t>& counts, double tol_count, double min_width,
                 bool last_level) {
  bool open = false;
  for (std::size_t k = 0; k < s.cuts.size(); ++k) {
    auto& c = s.cuts[k];
    if (c.done) continue;
    const std::uint64_t* h = counts.data() + k * std::size_t(s.cells);
    const double w = (c.hi - c.lo) / s.cells;
    // The cell b holding the target: below + sum(h[0..b)) <= target < below + sum(h[0..b]).
    double cum = double(c.below);
    int b = 0;
    for (; b < s.cells - 1 && cum + double(h[b]) <= c.target; ++b) cum += double(h[b]);
    const double left = c.lo + w * b, right = b == s.cells - 1 ? c.hi : c.lo + w * (b + 1);
    const double err_left = c.target - cum, err_right = cum + double(h[b]) - c.target;
    const bool fine = std::min(err_left, err_right) <= tol_count;
    if (fine || w <= min_width || last_level) {
      // Put the cut on the edge closer to the target; on a tie, the left edge.
      c.value = err_left <= err_right ? left : right;
      c.done = true;
    } else {
      c.below = std::uint64_t(cum);
      c.lo = left;
      c.hi = right;
      open = true;
    }
  }
  return open;
}

std::vector<double> separate_cuts(const std::vector<double>& cuts, int parts, double lo, double hi,
                                  double min_width) {
  // cuts holds parts-1 interior cuts; return parts+1 values with the domain edges.
  const double w = std::min(min_width, (hi - lo) / parts);
  std::vector<double> v(parts + 1);
  v[0] = lo;
  v[parts] = hi;
  for (int k = 1; k < parts; ++k) v[k] = std::clamp(cuts[k - 1], lo, hi);
  std::sort(v.begin() + 1, v.end() - 1);
  for (int k = 1; k < parts; ++k) v[k] = std::max(v[k], v[k - 1] + w);
  for (int k = parts - 1; k >= 1; --k) v[k] = std::min(v[k], v[k + 1] - w);
  return v;
}

}  // namespace drift
