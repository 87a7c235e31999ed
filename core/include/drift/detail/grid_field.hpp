// The device functor of a gridded field (drift/grid.hpp): frames of (u, v) at the nodes,
// interleaved as Vec2<Real>, interpolated bilinearly or bicubically in space and linearly
// in time (the two frames around a time blended at each node, before the interpolation in
// space). The frames live in memory that GridFrames (grid_engine.hpp) holds; this struct
// only points at them and is copied to the device by value. The scheme (Cubic) and whether
// a slice reads one frame or two (Two) are template arguments, so that each kernel holds
// only the registers it needs.
#pragma once

#include <climits>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <type_traits>
#include <vector>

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
  bool cubic;  ///< the scheme the field was built for (which GridField<Real, Cubic> visits)
};

/// Catmull-Rom weights (Keys' cubic convolution, a = -1/2) of the nodes -1, 0, 1, 2 at t in
/// [0, 1]. Every multiply-add here and below is an explicit fmadd: the device compiler would
/// otherwise fuse them as it sees fit in each kernel that inlines them, and the same particle
/// would round differently on the advance's two paths (a rank's own, and arrivals).
template <class Real>
DRIFT_INLINE void catmull_rom(Real t, Real w[4]) {
  const Real t2 = t * t, s = t - Real(1);
  w[0] = Real(-0.5) * t * (s * s);                                    // (-t^3 + 2t^2 - t) / 2
  w[1] = Real(0.5) * fmadd(t2, fmadd(Real(3), t, Real(-5)), Real(2));  // (3t^3 - 5t^2 + 2) / 2
  w[2] = Real(0.5) * t * fmadd(t, fmadd(Real(-3), t, Real(4)), Real(1));  // (-3t^3 + 4t^2 + t) / 2
  w[3] = Real(0.5) * t2 * s;                                          // (t^3 - t^2) / 2
}

/// w0 a0 + w1 a1 + w2 a2 + w3 a3, fused in a fixed order.
template <class Real>
DRIFT_INLINE Real weighted4(const Real w[4], Real a0, Real a1, Real a2, Real a3) {
  return fmadd(w[3], a3, fmadd(w[2], a2, fmadd(w[1], a1, w[0] * a0)));
}

/// floor(f) as an int, saturated at INT_MIN and INT_MAX, NaN as 0: one conversion on the
/// device, the same values on the host.
template <class Real>
DRIFT_INLINE int floor_int(Real f) {
#if defined(__CUDA_ARCH__)
  if constexpr (std::is_same<Real, double>::value)
    return __double2int_rd(f);
  else
    return __float2int_rd(f);
#else
  const Real c = std::floor(f);
  if (!(c == c)) return 0;
  return c >= Real(INT_MAX) ? INT_MAX : c <= Real(INT_MIN) ? INT_MIN : int(c);
#endif
}

/// The cell of coordinate f (in node units) on an axis of n nodes: its first node and the
/// offset in it. A closed axis keeps the cell within [0, n - 2]; a periodic one wraps.
/// (The clamp and the wrap on the int take fewer instructions than on floor(f). The cell
/// and the offset are the same: the int holds floor(f), or the clamped node, exactly.)
template <class Real>
DRIFT_INLINE int grid_cell(Real f, int n, int m, Real* t) {
  int i = floor_int(f);
  if (m == 0) i = i < 0 ? 0 : i > n - 2 ? n - 2 : i;
  *t = f - Real(i);
  if (m > 0 && unsigned(i) >= unsigned(m)) {  // outside [0, m): wrapped
    i %= m;
    if (i < 0) i += m;
  }
  return i;
}

/// Node k of a frame: on the device one vector load through the read-only cache (frames
/// are allocated whole, so every node is aligned to its size).
template <class Real>
DRIFT_INLINE Vec2<Real> load_node(const Vec2<Real>* uv, std::size_t k) {
#if defined(__CUDA_ARCH__)
  if constexpr (std::is_same<Real, double>::value) {
    const double2 v = __ldg(reinterpret_cast<const double2*>(uv) + k);
    return {v.x, v.y};
  } else {
    const float2 v = __ldg(reinterpret_cast<const float2*>(uv) + k);
    return {v.x, v.y};
  }
#else
  return uv[k];
#endif
}

/// (1 - w) a + w b: two frames blended at one node, in one rounding order for the kernels
/// that blend each node they load (TwoFrames) and for BlendKernel, which blends a whole
/// frame once for a stage time. So both give the same velocity to the last bit.
template <class Real>
DRIFT_INLINE Vec2<Real> blend(Vec2<Real> a, Vec2<Real> b, Real w) {
  const Real s = Real(1) - w;
  return {fmadd(w, b.x, s * a.x), fmadd(w, b.y, s * a.y)};
}

/// The nodes of one frame.
template <class Real>
struct OneFrame {
  const Vec2<Real>* uv;
  DRIFT_INLINE Vec2<Real> operator()(std::size_t k) const { return load_node(uv, k); }
};

/// The nodes of frame `uv` blended with frame `later` by weight w, when `two`; else of `uv`.
template <class Real>
struct TwoFrames {
  const Vec2<Real>* uv;
  const Vec2<Real>* later;
  Real w;
  bool two;  ///< the same for every particle: a branch without divergence
  DRIFT_INLINE Vec2<Real> operator()(std::size_t k) const {
    const Vec2<Real> a = load_node(uv, k);
    return two ? blend(a, load_node(later, k), w) : a;
  }
};

/// The grid's velocity at (x, y) from nodes of one frame (Two = false) or of two frames
/// blended at each node (Two = true): bicubic when Cubic, else bilinear. The bilinear
/// kernels of one frame hold the fewest registers, which the device's advance needs most.
template <class Real, bool Cubic = false, bool Two = false>
struct GridFrameView {
  std::conditional_t<Two, TwoFrames<Real>, OneFrame<Real>> nodes;

  /// Node (i, j).
  DRIFT_INLINE Vec2<Real> node(const GridLayout<Real>& g, int i, int j) const {
    return nodes(std::size_t(j) * std::size_t(g.nx) + std::size_t(i));
  }

  DRIFT_INLINE Vec2<Real> velocity(const GridLayout<Real>& g, Real x, Real y) const {
    Real tx, ty;
    // The cell's offset is f - floor(f): f rounded once, not fused into that subtraction.
    const int i = grid_cell(mul_rn(x - g.ox, g.inv_hx), g.nx, g.mx, &tx);
    const int j = grid_cell(mul_rn(y - g.oy, g.inv_hy), g.ny, g.my, &ty);
    if constexpr (Cubic)
      return bicubic(g, i, j, tx, ty);
    else
      return bilinear(g, i, j, tx, ty);
  }

  DRIFT_INLINE Vec2<Real> bilinear(const GridLayout<Real>& g, int i, int j, Real tx, Real ty) const {
    const int i1 = g.mx > 0 && i + 1 == g.mx ? 0 : i + 1;
    const int j1 = g.my > 0 && j + 1 == g.my ? 0 : j + 1;
    const Vec2<Real> a = node(g, i, j), b = node(g, i1, j), c = node(g, i, j1), d = node(g, i1, j1);
    const Real sx = Real(1) - tx, sy = Real(1) - ty;
    const Real lo_x = fmadd(tx, b.x, sx * a.x), hi_x = fmadd(tx, d.x, sx * c.x);
    const Real lo_y = fmadd(tx, b.y, sx * a.y), hi_y = fmadd(tx, d.y, sx * c.y);
    return {fmadd(ty, hi_x, sy * lo_x), fmadd(ty, hi_y, sy * lo_y)};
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
    if (idx[0] == -1) p[0] = {fmadd(Real(3), p[1].x - p[2].x, p[3].x), fmadd(Real(3), p[1].y - p[2].y, p[3].y)};
    if (idx[3] == -2) p[3] = {fmadd(Real(3), p[2].x - p[1].x, p[0].x), fmadd(Real(3), p[2].y - p[1].y, p[0].y)};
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
      row[r] = {weighted4(wx, p[0].x, p[1].x, p[2].x, p[3].x), weighted4(wx, p[0].y, p[1].y, p[2].y, p[3].y)};
    }
    fill_ghosts(jy, row);
    return {weighted4(wy, row[0].x, row[1].x, row[2].x, row[3].x),
            weighted4(wy, row[0].y, row[1].y, row[2].y, row[3].y)};
  }
};

/// The field at one time: one frame (a frame of the series, or two blended once for this
/// time: BlendKernel), or two frames blended at each node (Two).
template <class Real, bool Cubic = false, bool Two = false>
struct GridSlice {
  GridLayout<Real> g;
  GridFrameView<Real, Cubic, Two> f;
  DRIFT_INLINE Vec2<Real> velocity(Real x, Real y) const { return f.velocity(g, x, y); }
};

/// Frames blended once for the stage times of one launch (GridFrames holds them): at(t)
/// of a GridField looks here first. Host memory, read on the host only.
template <class Real>
struct BlendedFrames {
  std::vector<double> times;
  std::vector<const Vec2<Real>*> frames;
  const Vec2<Real>* find(double t) const {
    for (std::size_t i = 0; i < times.size(); ++i)
      if (times[i] == t) return frames[i];
    return nullptr;
  }
};

/// A gridded field over the frames resident for a launch: frame[k] at time[k], increasing.
/// One frame: steady. Its stage slices (`at`) are of one frame when Two is false: a frame
/// blended for that time, or the series' frame at it; GridFrames says when every slice of a
/// launch is. `velocity(x, y, t)` (the integrators that choose their own times) blends at
/// each node.
template <class Real, bool Cubic = false, bool Two = true>
struct GridField {
  /// The bilinear float64 advance of one-frame slices waits on its node loads, so it asks
  /// for 4 blocks of 256 threads a multiprocessor (launch bounds: at most 64 registers,
  /// where it would take 74 and fit 3): more warps to hide that wait, for a few bytes of
  /// spill. Sm_90 builds of the other kernels of grids spill more than they gain at 4.
  static constexpr int min_blocks_per_sm = !Cubic && !Two && sizeof(Real) == 8 ? 4 : 1;
  /// Each block of the device's advance takes up to 16 runs of slots in turn: in the cell
  /// order a block's particles then share the nodes its first runs loaded into L1.
  static constexpr int slot_runs = 16;
  GridLayout<Real> g;
  const Vec2<Real>* frame[kMaxGridFrames];
  double time[kMaxGridFrames];
  int count;
  const BlendedFrames<Real>* blended;  ///< null when none are

  /// The frames around t (clamped to the frames held): the earlier one, the later one and
  /// its weight, and whether both count (0 < w < 1; at w = 1 the later one alone).
  DRIFT_INLINE TwoFrames<Real> around(double t) const {
    if (count == 1) return {frame[0], frame[0], Real(0), false};
    int k = 0;
    while (k + 2 < count && t >= time[k + 1]) ++k;
    double w = (t - time[k]) / (time[k + 1] - time[k]);
    if (w >= 1) return {frame[k + 1], frame[k + 1], Real(0), false};
    w = w < 0 ? 0 : w;
    return {frame[k], frame[k + 1], Real(w), w > 0};
  }
  DRIFT_INLINE Vec2<Real> velocity(Real x, Real y, Real t) const {
    return GridSlice<Real, Cubic, true>{g, {around(double(t))}}.velocity(x, y);
  }

  /// The slice at time t, made on the host for a launch's stages.
  GridSlice<Real, Cubic, Two> at(double t) const {
    if (blended)
      if (const Vec2<Real>* b = blended->find(t)) return single(b);
    const TwoFrames<Real> n = around(t);
    if constexpr (Two) {
      return {g, {n}};
    } else {
      if (n.two) throw std::logic_error("grid field: a slice of one frame asked for at a time between frames");
      return single(n.uv);
    }
  }

  /// The same field with scheme C, its slices of two frames or not (T).
  template <bool C, bool T = Two>
  GridField<Real, C, T> as() const {
    GridField<Real, C, T> f{};
    f.g = g;
    for (int k = 0; k < kMaxGridFrames; ++k) f.frame[k] = frame[k], f.time[k] = time[k];
    f.count = count;
    f.blended = blended;
    return f;
  }

 private:
  GridSlice<Real, Cubic, Two> single(const Vec2<Real>* uv) const {
    GridSlice<Real, Cubic, Two> s{g, {}};
    if constexpr (Two)
      s.f.nodes = {uv, uv, Real(0), false};
    else
      s.f.nodes = {uv};
    return s;
  }
};

/// Calls fn with f as the GridField of the scheme its layout names (bilinear or bicubic),
/// with slices of one frame (Two = false) or of two.
template <bool Two, class Real, class Fn>
void visit_scheme(const GridField<Real>& f, Fn&& fn) {
  if (f.g.cubic)
    fn(f.template as<true, Two>());
  else
    fn(f.template as<false, Two>());
}

/// Times one BlendKernel writes at most.
constexpr int kMaxBlendOut = 4;

/// Writes frames uv and later blended for `count` times (weight w[i] of `later`; blend(), as
/// the kernels that blend at each node do) into out[i]: each node of the two read once.
template <class Real>
struct BlendKernel {
  const Vec2<Real>* uv;
  const Vec2<Real>* later;
  Vec2<Real>* out[kMaxBlendOut];
  Real w[kMaxBlendOut];
  int count;
  DRIFT_INLINE void operator()(std::size_t k) const {
    const Vec2<Real> a = load_node(uv, k), b = load_node(later, k);
    for (int i = 0; i < count; ++i) out[i][k] = blend(a, b, w[i]);
  }
};

}  // namespace drift::detail
