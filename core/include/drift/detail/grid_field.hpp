// The device functor of a gridded field (drift/grid.hpp): frames of (u, v) at the nodes,
// interleaved as Vec2<Real>, interpolated bilinearly or bicubically in space and linearly
// in time. The frames live in memory that GridFrames (grid_frames.hpp) holds; this struct
// only points at them and is copied to the device by value.
#pragma once

#include <cmath>

#include "drift/macros.hpp"

namespace drift::detail {

/// Frames a launch may use at once: a launch of up to kMaxFusedSteps steps spans at most
/// kMaxGridFrames - 1 frame intervals (GridFrames::prepare says so otherwise).
constexpr int kMaxGridFrames = 4;

/// The grid as the kernels see it. A periodic axis has `m` distinct nodes (m = n when the
/// file leaves out the node at the far end, m = n - 1 when it repeats the first there) and
/// wraps node indices modulo m; a closed one has m = 0, and the bicubic stencil extends past
/// its first and last node by cubic extrapolation (which keeps the scheme third order).
template <class Real>
struct GridLayout {
  Real ox, oy, inv_hx, inv_hy;
  int nx, ny;
  int mx, my;  ///< periodic node counts, 0 on a closed axis
  bool cubic;
};

/// Catmull-Rom weights (Keys' cubic convolution, a = -1/2) of the nodes -1, 0, 1, 2 at t in [0, 1].
template <class Real>
DRIFT_INLINE void catmull_rom(Real t, Real w[4]) {
  const Real t2 = t * t, t3 = t2 * t;
  w[0] = Real(0.5) * (-t3 + Real(2) * t2 - t);
  w[1] = Real(0.5) * (Real(3) * t3 - Real(5) * t2 + Real(2));
  w[2] = Real(0.5) * (Real(-3) * t3 + Real(4) * t2 + t);
  w[3] = Real(0.5) * (t3 - t2);
}

/// The cell of coordinate f (in node units) on an axis of n nodes: its first node and the
/// offset in it. A closed axis keeps the cell within [0, n - 2]; a periodic one wraps.
template <class Real>
DRIFT_INLINE int grid_cell(Real f, int n, int m, Real* t) {
  Real c = std::floor(f);
  if (m == 0) c = c < Real(0) ? Real(0) : c > Real(n - 2) ? Real(n - 2) : c;
  *t = f - c;
  int i = int(c);
  if (m > 0) {
    i %= m;
    if (i < 0) i += m;
  }
  return i;
}

/// One frame of the grid: the velocity at (x, y).
template <class Real>
struct GridFrameView {
  const Vec2<Real>* uv;

  DRIFT_INLINE Vec2<Real> node(const GridLayout<Real>& g, int i, int j) const {
    return uv[std::size_t(j) * std::size_t(g.nx) + std::size_t(i)];
  }

  DRIFT_INLINE Vec2<Real> velocity(const GridLayout<Real>& g, Real x, Real y) const {
    Real tx, ty;
    const int i = grid_cell((x - g.ox) * g.inv_hx, g.nx, g.mx, &tx);
    const int j = grid_cell((y - g.oy) * g.inv_hy, g.ny, g.my, &ty);
    return g.cubic ? bicubic(g, i, j, tx, ty) : bilinear(g, i, j, tx, ty);
  }

  DRIFT_INLINE Vec2<Real> bilinear(const GridLayout<Real>& g, int i, int j, Real tx, Real ty) const {
    const int i1 = g.mx > 0 && i + 1 == g.mx ? 0 : i + 1;
    const int j1 = g.my > 0 && j + 1 == g.my ? 0 : j + 1;
    const Vec2<Real> a = node(g, i, j), b = node(g, i1, j), c = node(g, i, j1), d = node(g, i1, j1);
    const Real sx = Real(1) - tx, sy = Real(1) - ty;
    return {sy * (sx * a.x + tx * b.x) + ty * (sx * c.x + tx * d.x),
            sy * (sx * a.y + tx * b.y) + ty * (sx * c.y + tx * d.y)};
  }

  /// Node k = -1..2 of the stencil around cell i on an axis of n nodes (m periodic): the
  /// index, or -1 (before the first node) / -2 (past the last) for extrapolated ones.
  DRIFT_INLINE static int stencil(int i, int k, int n, int m) {
    int a = i - 1 + k;
    if (m > 0) return a < 0 ? a + m : a >= m ? a - m : a;
    return a < 0 ? -1 : a >= n ? -2 : a;
  }

  /// Values of the four stencil nodes with closed-axis ghosts filled by cubic extrapolation
  /// (f(-1) = 3 f(0) - 3 f(1) + f(2), and the same past the last node).
  DRIFT_INLINE static void fill_ghosts(const int idx[4], Vec2<Real> p[4]) {
    if (idx[0] == -1) p[0] = {Real(3) * (p[1].x - p[2].x) + p[3].x, Real(3) * (p[1].y - p[2].y) + p[3].y};
    if (idx[3] == -2) p[3] = {Real(3) * (p[2].x - p[1].x) + p[0].x, Real(3) * (p[2].y - p[1].y) + p[0].y};
  }

  DRIFT_INLINE Vec2<Real> bicubic(const GridLayout<Real>& g, int i, int j, Real tx, Real ty) const {
    Real wx[4], wy[4];
    catmull_rom(tx, wx);
    catmull_rom(ty, wy);
    int ix[4], jy[4];
    for (int k = 0; k < 4; ++k) {
      ix[k] = stencil(i, k, g.nx, g.mx);
      jy[k] = stencil(j, k, g.ny, g.my);
    }
    Vec2<Real> row[4];
    for (int r = 0; r < 4; ++r) {
      if (jy[r] < 0) continue;  // a ghost row: extrapolated from the rows below
      Vec2<Real> p[4];
      for (int k = 0; k < 4; ++k) p[k] = ix[k] < 0 ? Vec2<Real>{Real(0), Real(0)} : node(g, ix[k], jy[r]);
      fill_ghosts(ix, p);
      row[r] = {wx[0] * p[0].x + wx[1] * p[1].x + wx[2] * p[2].x + wx[3] * p[3].x,
                wx[0] * p[0].y + wx[1] * p[1].y + wx[2] * p[2].y + wx[3] * p[3].y};
    }
    fill_ghosts(jy, row);
    return {wy[0] * row[0].x + wy[1] * row[1].x + wy[2] * row[2].x + wy[3] * row[3].x,
            wy[0] * row[0].y + wy[1] * row[1].y + wy[2] * row[2].y + wy[3] * row[3].y};
  }
};

/// The field at one time: frame a, or a and b weighted (1 - w, w).
template <class Real>
struct GridSlice {
  GridLayout<Real> g;
  GridFrameView<Real> a, b;
  Real w;
  bool two;  ///< the same for every particle: a branch without divergence
  DRIFT_INLINE Vec2<Real> velocity(Real x, Real y) const {
    const Vec2<Real> p = a.velocity(g, x, y);
    if (!two) return p;
    const Vec2<Real> q = b.velocity(g, x, y);
    const Real s = Real(1) - w;
    return {s * p.x + w * q.x, s * p.y + w * q.y};
  }
};

/// A gridded field over the frames resident for a launch: frame[k] at time[k], increasing.
/// One frame: steady.
template <class Real>
struct GridField {
  GridLayout<Real> g;
  const Vec2<Real>* frame[kMaxGridFrames];
  double time[kMaxGridFrames];
  int count;

  /// The frames around t and the weight of the later one (clamped to the frames held).
  DRIFT_INLINE GridSlice<Real> slice(double t) const {
    if (count == 1) return {g, {frame[0]}, {frame[0]}, Real(0), false};
    int k = 0;
    while (k + 2 < count && t >= time[k + 1]) ++k;
    double w = (t - time[k]) / (time[k + 1] - time[k]);
    w = w < 0 ? 0 : w > 1 ? 1 : w;
    return {g, {frame[k]}, {frame[k + 1]}, Real(w), w > 0};
  }
  DRIFT_INLINE Vec2<Real> velocity(Real x, Real y, Real t) const { return slice(double(t)).velocity(x, y); }
  GridSlice<Real> at(double t) const { return slice(t); }
};

}  // namespace drift::detail
