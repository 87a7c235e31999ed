// GridSeries and the checks of a gridded field against its scene (drift/grid.hpp).
#include <cmath>
#include <cstdio>
#include <memory>
#include <utility>

#include "drift/detail/format.hpp"
#include "drift/error.hpp"
#include "drift/grid.hpp"

namespace drift {

namespace {
std::string num(double v) { return detail::format_number(v, 9); }
/// "2nd", "3rd", "4th", "11th", "21st".
std::string ordinal(int n) {
  const int last = n % 10, tens = n % 100;
  const char* suffix = tens >= 11 && tens <= 13 ? "th" : last == 1 ? "st" : last == 2 ? "nd" : last == 3 ? "rd" : "th";
  return std::to_string(n) + suffix;
}
}  // namespace

std::string GridGeometry::describe() const {
  return "[" + num(ox) + ", " + num(x_hi()) + "] x [" + num(oy) + ", " + num(y_hi()) + "] (" + std::to_string(nx) +
         " x " + std::to_string(ny) + " nodes)";
}

std::string GridArrays::describe() const {
  return u.empty() ? "array '" + vector + "'" : "arrays '" + u + "' and '" + v + "'";
}

void check_grid_frame(const GridGeometry& g, const GridFrame& f, const std::string& where) {
  const std::size_t n = g.nodes();
  if (f.u.size() != n || f.v.size() != n)
    throw Error(where + ": u and v must hold " + std::to_string(n) + " values each (" + std::to_string(g.nx) + " x " +
                std::to_string(g.ny) + " nodes; got " + std::to_string(f.u.size()) + " and " +
                std::to_string(f.v.size()) + ")");
  for (std::size_t k = 0; k < n; ++k)
    if (!std::isfinite(f.u[k]) || !std::isfinite(f.v[k]))
      throw Error(where + ": " + (std::isfinite(f.u[k]) ? "v" : "u") + " is not finite at node (" +
                  std::to_string(k % std::size_t(g.nx)) + ", " + std::to_string(k / std::size_t(g.nx)) + ") (got " +
                  num(std::isfinite(f.u[k]) ? f.v[k] : f.u[k]) + ")");
}

namespace {
void check_geometry(const GridGeometry& g, const std::string& where) {
  if (g.nx < 2 || g.ny < 2)
    throw Error(where + ": a grid needs at least 2 x 2 nodes (got " + std::to_string(g.nx) + " x " +
                std::to_string(g.ny) + ")");
  if (!(g.hx > 0) || !(g.hy > 0) || !std::isfinite(g.hx) || !std::isfinite(g.hy) || !std::isfinite(g.ox) ||
      !std::isfinite(g.oy))
    throw Error(where + ": the grid's spacing must be finite and > 0 and its origin finite (got spacing " + num(g.hx) +
                ", " + num(g.hy) + ", origin " + num(g.ox) + ", " + num(g.oy) + ")");
  if (g.nx > (std::int64_t(1) << 30) || g.ny > (std::int64_t(1) << 30) || g.nodes() > (std::size_t(1) << 40))
    throw Error(where + ": the grid of " + std::to_string(g.nx) + " x " + std::to_string(g.ny) +
                " nodes is too large (at most 2^30 a side and 2^40 nodes)");
}
void check_times(const std::vector<double>& t, const std::string& where) {
  if (t.empty()) throw Error(where + ": a series needs at least one frame");
  for (std::size_t k = 0; k < t.size(); ++k) {
    if (!std::isfinite(t[k])) throw Error(where + ": frame " + std::to_string(k) + "'s time is not finite");
    if (k > 0 && !(t[k] > t[k - 1]))
      throw Error(where + ": frame times must increase (frame " + std::to_string(k) + " at " + num(t[k]) +
                  " follows frame " + std::to_string(k - 1) + " at " + num(t[k - 1]) + ")");
  }
}
}  // namespace

GridSeries GridSeries::steady(const GridGeometry& g, GridFrame frame) {
  std::vector<GridFrame> frames;
  frames.push_back(std::move(frame));
  return in_memory(g, {0.0}, std::move(frames));
}

GridSeries GridSeries::in_memory(const GridGeometry& g, std::vector<double> times, std::vector<GridFrame> frames) {
  check_geometry(g, "field");
  check_times(times, "field");
  if (frames.size() != times.size())
    throw Error("field: " + std::to_string(times.size()) + " times for " + std::to_string(frames.size()) + " frames");
  for (std::size_t k = 0; k < frames.size(); ++k) check_grid_frame(g, frames[k], "field: frame " + std::to_string(k));
  GridSeries s;
  s.geometry_ = g;
  s.times_ = std::move(times);
  s.held_ = std::make_shared<std::vector<GridFrame>>(std::move(frames));
  return s;
}

GridSeries GridSeries::on_demand(const GridGeometry& g, std::vector<double> times,
                                 std::function<GridFrame(std::size_t)> load,
                                 std::function<std::string(std::size_t)> where) {
  check_geometry(g, where ? where(0) : "field");
  check_times(times, where ? where(0) : "field");
  GridSeries s;
  s.geometry_ = g;
  s.times_ = std::move(times);
  s.load_ = std::move(load);
  s.where_ = std::move(where);
  return s;
}

std::string GridSeries::where(std::size_t k) const {
  return where_ ? where_(k) : "frame " + std::to_string(k);
}

GridFrame GridSeries::load(std::size_t k) const {
  if (k >= times_.size())
    throw Error("field: frame " + std::to_string(k) + " does not exist (the series has " +
                std::to_string(times_.size()) + ")");
  if (held_) return (*held_)[k];
  GridFrame f = load_(k);
  check_grid_frame(geometry_, f, where(k));
  return f;
}

void GridSeries::replace(std::size_t k, GridFrame frame) {
  if (!held_)
    throw Error("field: the frames of " + where(0) + " are read from files; only a series given in code is replaced");
  if (k >= held_->size())
    throw Error("field: frame " + std::to_string(k) + " does not exist (the series has " +
                std::to_string(held_->size()) + ")");
  check_grid_frame(geometry_, frame, "field: frame " + std::to_string(k));
  (*held_)[k] = std::move(frame);
}

GridSeries coarsen_grid(const GridSeries& fine, int stride) {
  if (stride == 1) return fine;
  const GridGeometry& g = fine.geometry();
  const std::string at = " at field.stride = " + std::to_string(stride);
  if (stride < 1) throw Error(fine.where(0) + ": field.stride must be >= 1 (got " + std::to_string(stride) + ")");
  GridGeometry c = g;
  c.nx = (g.nx - 1) / stride + 1;
  c.ny = (g.ny - 1) / stride + 1;
  c.hx = g.hx * stride;
  c.hy = g.hy * stride;
  if (c.nx < 2 || c.ny < 2)
    throw Error(fine.where(0) + at + ": every " + ordinal(stride) + " node of its " + std::to_string(g.nx) +
                " x " + std::to_string(g.ny) + " leaves " + std::to_string(c.nx) + " x " + std::to_string(c.ny) +
                " (a grid needs at least 2 x 2)");
  auto src = std::make_shared<const GridSeries>(fine);
  return GridSeries::on_demand(
      c, fine.times(),
      [src, c, stride](std::size_t k) {
        const GridFrame f = src->load(k);
        const std::size_t fx = std::size_t(src->geometry().nx);
        GridFrame out;
        out.u.resize(c.nodes());
        out.v.resize(c.nodes());
        for (std::size_t j = 0; j < std::size_t(c.ny); ++j)
          for (std::size_t i = 0; i < std::size_t(c.nx); ++i) {
            const std::size_t from = i * std::size_t(stride) + fx * j * std::size_t(stride);
            out.u[i + std::size_t(c.nx) * j] = f.u[from];
            out.v[i + std::size_t(c.nx) * j] = f.v[from];
          }
        return out;
      },
      [src, at](std::size_t k) { return src->where(k) + at; });
}

namespace detail {

std::int64_t periodic_nodes(std::int64_t n, double h, double period) {
  const double tol = 1e-6 * period;
  if (std::fabs(double(n - 1) * h - period) <= tol) return n - 1;
  if (std::fabs(double(n) * h - period) <= tol) return n;
  return 0;
}

void check_grid_covers(const GridGeometry& g, const Scene& s, const std::string& where) {
  const std::string domain =
      "the domain [" + num(s.lo_x) + ", " + num(s.hi_x) + "] x [" + num(s.lo_y) + ", " + num(s.hi_y) + "]";
  if (s.boundary == Boundary::periodic) {
    const double wx = s.hi_x - s.lo_x, wy = s.hi_y - s.lo_y;
    const bool starts = std::fabs(g.ox - s.lo_x) <= 1e-6 * wx && std::fabs(g.oy - s.lo_y) <= 1e-6 * wy;
    if (!starts || periodic_nodes(g.nx, g.hx, wx) == 0 || periodic_nodes(g.ny, g.hy, wy) == 0)
      throw Error(where + ": the grid " + g.describe() + " does not fit " + domain +
                  ", which is periodic: the grid must start at domain.lo and its nodes span one period, "
                  "either with the last node repeating the first ((n - 1) spacings = the width) or without it "
                  "(n spacings = the width)");
  } else {
    const double tx = 1e-9 * (s.hi_x - s.lo_x), ty = 1e-9 * (s.hi_y - s.lo_y);
    if (g.ox > s.lo_x + tx || g.x_hi() < s.hi_x - tx || g.oy > s.lo_y + ty || g.y_hi() < s.hi_y - ty)
      throw Error(where + ": the grid " + g.describe() + " does not cover " + domain);
  }
  if (s.interpolation == Interpolation::cubic && (g.nx < 4 || g.ny < 4))
    throw Error(where + ": field.interpolation = \"cubic\" needs at least 4 x 4 nodes (got " + std::to_string(g.nx) +
                " x " + std::to_string(g.ny) + ")");
}

void check_grid_times(const GridSeries& series, const Scene& s, const std::string& where) {
  if (series.is_steady()) return;
  const double first = series.times().front(), last = series.times().back();
  const double end = s.t0 + double(s.steps) * s.dt, slack = 1e-9 * (last - first);
  if (s.t0 < first - slack || end > last + slack)
    throw Error(where + ": the run's times " + num(s.t0) + " to " + num(end) + " (time.t0 + time.steps x time.dt) " +
                "are not all within the series' frames: the first frame is at " + num(first) + ", the last at " +
                num(last));
}

}  // namespace detail

}  // namespace drift
