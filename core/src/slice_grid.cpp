#include "drift/slice_grid.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "drift/error.hpp"

namespace drift {

namespace {
std::vector<double> linspace(double lo, double hi, int n) {
  std::vector<double> v(n + 1);
  for (int i = 0; i <= n; ++i) v[i] = lo + (hi - lo) * double(i) / double(n);
  v[n] = hi;
  return v;
}
}  // namespace

SliceGrid::SliceGrid(int px, int py, const Box& d) : px_(px), py_(py) {
  if (px < 1 || py < 1) throw Error("slice grid: px and py must be >= 1");
  xcuts_ = linspace(d.lo_x, d.hi_x, px);
  const auto col = linspace(d.lo_y, d.hi_y, py);
  ycuts_.reserve(std::size_t(px) * (py + 1));
  for (int c = 0; c < px; ++c) ycuts_.insert(ycuts_.end(), col.begin(), col.end());
}

SliceGrid::SliceGrid(int px, int py, std::vector<double> xcuts, std::vector<double> ycuts)
    : px_(px), py_(py), xcuts_(std::move(xcuts)), ycuts_(std::move(ycuts)) {
  if (px < 1 || py < 1) throw Error("slice grid: px and py must be >= 1");
  if (xcuts_.size() != std::size_t(px) + 1 || ycuts_.size() != std::size_t(px) * (py + 1))
    throw Error("slice grid: expected " + std::to_string(px + 1) + " x-cuts and " +
                std::to_string(px * (py + 1)) + " y-cuts");
  for (int i = 0; i < px; ++i)
    if (!(xcuts_[i] <= xcuts_[i + 1])) throw Error("slice grid: x-cuts must be non-decreasing");
  for (int c = 0; c < px; ++c)
    for (int j = 0; j < py; ++j)
      if (!(ycuts_[c * (py + 1) + j] <= ycuts_[c * (py + 1) + j + 1]))
        throw Error("slice grid: y-cuts of each column must be non-decreasing");
}

Box SliceGrid::subdomain(int rank) const {
  const int c = column_of(rank), r = row_of(rank);
  const double* yc = ycuts_.data() + c * (py_ + 1);
  return {xcuts_[c], yc[r], xcuts_[c + 1], yc[r + 1]};
}

Layout choose_layout(int nranks, double aspect, int want_px, int want_py) {
  if (want_px > 0 && want_py > 0) {
    // In 64 bits: each may be up to 2^20, and an int product would wrap.
    const long long cells = static_cast<long long>(want_px) * want_py;
    if (cells != nranks)
      throw Error("scene key 'decomposition.px' x 'decomposition.py' = " + std::to_string(want_px) + " x " +
                  std::to_string(want_py) + " = " + std::to_string(cells) +
                  " does not match the " + std::to_string(nranks) + " MPI ranks");
    return {want_px, want_py};
  }
  if (want_px > 0 || want_py > 0) {
    const int given = want_px > 0 ? want_px : want_py;
    if (nranks % given != 0)
      throw Error(std::string("scene key 'decomposition.") + (want_px > 0 ? "px" : "py") + "' = " +
                  std::to_string(given) + " does not divide the " + std::to_string(nranks) + " MPI ranks");
    return want_px > 0 ? Layout{given, nranks / given} : Layout{nranks / given, given};
  }
  Layout best{1, nranks};
  double best_cost = std::numeric_limits<double>::infinity();
  for (int px = 1; px <= nranks; ++px) {
    if (nranks % px) continue;
    const int py = nranks / px;
    // A cell is (aspect/px) wide and (1/py) high: minimise |log(width/height)|.
    const double cost = std::fabs(std::log(aspect * py / px));
    if (cost < best_cost - 1e-12) {
      best_cost = cost;
      best = {px, py};
    }
  }
  return best;
}

SliceGrid first_grid(int nranks, const Box& d, int want_px, int want_py, const std::vector<double>& x_cuts,
                     const std::vector<double>& y_cuts) {
  const int cut_px = x_cuts.empty() ? 0 : int(x_cuts.size()) + 1;
  const int cut_py = y_cuts.empty() ? 0 : int(y_cuts.size()) + 1;
  const std::string from_x = cut_px ? "'decomposition.x_cuts' (" + std::to_string(cut_px) + " columns)"
                                    : "'decomposition.px' = " + std::to_string(want_px);
  const std::string from_y = cut_py ? "'decomposition.y_cuts' (" + std::to_string(cut_py) + " rows)"
                                    : "'decomposition.py' = " + std::to_string(want_py);
  const int px = cut_px ? cut_px : want_px, py = cut_py ? cut_py : want_py;
  if (cut_px || cut_py) {
    const std::string ranks = " the " + std::to_string(nranks) + " MPI ranks";
    const long long cells = static_cast<long long>(px) * py;
    if (px > 0 && py > 0 && cells != nranks)
      throw Error("scene keys " + from_x + " and " + from_y + " make " + std::to_string(cells) +
                  " cells, which do not match" + ranks);
    if ((px > 0) != (py > 0) && nranks % (px > 0 ? px : py) != 0)
      throw Error("scene key " + (px > 0 ? from_x : from_y) + " does not divide" + ranks);
  }
  const Layout l = choose_layout(nranks, (d.hi_x - d.lo_x) / (d.hi_y - d.lo_y), px, py);
  std::vector<double> xc = linspace(d.lo_x, d.hi_x, l.px), col = linspace(d.lo_y, d.hi_y, l.py);
  if (cut_px) std::copy(x_cuts.begin(), x_cuts.end(), xc.begin() + 1);
  if (cut_py) std::copy(y_cuts.begin(), y_cuts.end(), col.begin() + 1);
  std::vector<double> yc;
  yc.reserve(std::size_t(l.px) * (l.py + 1));
  for (int c = 0; c < l.px; ++c) yc.insert(yc.end(), col.begin(), col.end());
  return SliceGrid(l.px, l.py, std::move(xc), std::move(yc));
}

}  // namespace drift
