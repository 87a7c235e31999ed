// The particle step's kernels, written once for both backends: AdvanceKernel (the fused
// steps of one particle, its owner lookup and the arrivals of an exchange advanced from
// their records), RelabelKernel (owners in a new grid) and InitKernel (the initial
// particles). Simulation (simulation.hpp) launches them.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <optional>
#include <type_traits>

#include "drift/attribute_row.hpp"
#include "drift/domain.hpp"
#include "drift/fields.hpp"
#include "drift/initial.hpp"
#include "drift/integrators.hpp"
#include "drift/macros.hpp"
#include "drift/detail/particles.hpp"
#include "drift/slice_grid.hpp"

namespace drift {

/// Steps fused into one launch at most (exchange_every > 1): the particle stays in
/// registers between them.
constexpr int kMaxFusedSteps = 16;

/// The stages of up to kMaxFusedSteps consecutive steps, built on the host.
template <class Slice>
struct StepTable {
  Stages<Slice> step[kMaxFusedSteps];
  double t[kMaxFusedSteps];  ///< each step's start time
  int count;
};

/// Whether field F has near slices (fields.hpp) and integrator I evaluates stages near an
/// anchor; then `near_stages_reach` says which reach steps of dt allow, if any. (A function
/// of its own: nvcc compiles a discarded `if constexpr` branch inside a generic lambda, so the
/// call of `near_reach` cannot sit in the engine's lambda.)
template <class F, class I>
constexpr bool near_stages_possible = detail::has_near<F>::value&& uses_near_stages<I>::value;
template <class F, class I>
std::optional<Reach> near_stages_reach(const F& field, double dt, bool device) {
  if constexpr (near_stages_possible<F, I>)
    return field.near_reach(dt, device);
  else
    return std::nullopt;
}

/// The blocks of kCountThreads threads a launch of a kernel over field F asks the device
/// to fit on one multiprocessor at once (CUDA's launch bounds, which cap its registers): a
/// field says so with `static constexpr int min_blocks_per_sm`; 1 (no cap) otherwise.
template <class F, class = void>
struct field_min_blocks : std::integral_constant<int, 1> {};
template <class F>
struct field_min_blocks<F, std::void_t<decltype(F::min_blocks_per_sm)>>
    : std::integral_constant<int, F::min_blocks_per_sm> {};
/// The most runs of kCountThreads consecutive slots a field asks each block of a device
/// launch to take in turn (`static constexpr int slot_runs`; 1 otherwise): a field read
/// from memory (a grid) finds in L1 what a block's earlier runs, near in the cell order,
/// loaded.
template <class F, class = void>
struct field_slot_runs : std::integral_constant<int, 1> {};
template <class F>
struct field_slot_runs<F, std::void_t<decltype(F::slot_runs)>> : std::integral_constant<int, F::slot_runs> {};

/// A distance attribute's word (float64 bits) plus a length, as a word.
DRIFT_INLINE std::uint64_t plus_length(std::uint64_t w, double len) {
  double d;
  std::memcpy(&d, &w, sizeof d);
  d += len;
  std::memcpy(&w, &d, sizeof d);
  return w;
}

/// Whether an AdvanceKernel adds each step's length to the distance attribute: fixed when
/// it is compiled (the device's launches: a launch without the distance would otherwise
/// hold the registers of the one with it, 4-9 more per thread) or read from `travelled`
/// at run time (the host, which chooses per block of slots).
enum class Track { at_run_time, never, always };

/// `count` steps of one particle (integrate, apply the walls, each step), then the
/// owner lookup. Returns the new owner of a particle that now belongs to another rank
/// and -1 otherwise, so the launch collects the leavers as it goes
/// (Backend::transform_select) and the exchange needs no pass over the store of its own.
/// Holes are advanced too and not stored: one path for every slot, all loads of a slot
/// issued together (the GPU waits for memory once, not twice).
/// With the distance attribute carried, each step adds its displacement's length to the
/// particle's column; with a user update (Update, not NoUpdate), the update runs after
/// each step of each particle (drift/attribute_row.hpp).
template <class Real, class Field, class Slice, class Integrator, class Update = NoUpdate,
          Track Tracking = Track::at_run_time>
struct AdvanceKernel {
  static constexpr int min_blocks_per_sm = field_min_blocks<Field>::value;
  static constexpr int slot_runs = field_slot_runs<Field>::value;
  Real *x, *y;
  Real *cx, *cy;  ///< compensation of x and y (Kahan); null when the run does not compensate
  int* dest;
  Field field;
  Integrator integrator;
  StepTable<Slice> steps;
  Domain<Real> domain;
  SliceGridView grid;
  Real dt;
  int rank;
  /// Right after an exchange, when every live particle is this rank's: a slot whose owner
  /// is another rank is then a leaver of that exchange, whose gather may run beside this
  /// launch (Migrator::begin), and is neither stored nor relabelled, as a hole is not.
  /// Otherwise (between exchanges, exchange_every > 1) only holes are.
  bool owned_only = false;
  /// The distance attribute's column (float64 bits); null when it is not carried (then
  /// Tracking is never or at_run_time; with always it is not null).
  std::uint64_t* travelled = nullptr;
  /// The user's update, the store's carried columns and the first user attribute's
  /// column (used only when Update is not NoUpdate), and the step as float64.
  Update update{};
  CarriedColumns columns{};
  int user = 0;
  double dt_exact = 0;
  /// The most runs of slots a device block may take now: slot_runs where the store is in
  /// the cell order, else 1 (slots in no order share no nodes, and the runs' loop costs).
  int runs_allowed = 1;

  DRIFT_INLINE static double length(Vec2<Real> d) { return sqrt(double(d.x) * double(d.x) + double(d.y) * double(d.y)); }
  /// Adds a path's length to slot i's distance.
  DRIFT_INLINE void add_travelled(std::size_t i, double len) const { travelled[i] = plus_length(travelled[i], len); }
  /// Runs the user's update on slot i, now at p at the end of step k.
  DRIFT_INLINE void update_after(std::size_t i, int k, Vec2<Real> p) const {
    if constexpr (detail::updates<Update>)
      update.update(AttributeRow(columns.col + user, i), p, steps.t[k] + dt_exact, dt_exact);
  }

  /// Whether slot i, whose owner was `before`, is left alone (not stored, not relabelled).
  DRIFT_INLINE bool skipped(int before) const { return owned_only ? before != rank : before == kHole; }

  /// The step with stages s from time t at p; the boundary rule read at run time (Rule =
  /// AnyBoundary) or fixed (BoundaryIs<B>; domain.hpp). Tracked: `len` gains the step's
  /// length (a flag of the code, not of the run: a pointer that may be null would keep `len`
  /// in memory rather than in a register on the device).
  template <bool Tracked, class Rule = AnyBoundary>
  DRIFT_INLINE Vec2<Real> step(const Stages<Slice>& s, Real t, Vec2<Real> p, double& len, Rule rule = {}) const {
    const Vec2<Real> d = integrator.increment(field, s, p, t, dt);
    if constexpr (Tracked) len += length(d);
    return domain.apply(Vec2<Real>{p.x + d.x, p.y + d.y}, rule);
  }
  /// The same with Kahan summation: c holds what the last additions lost, and is put back
  /// first.
  template <bool Tracked, class Rule = AnyBoundary>
  DRIFT_INLINE Vec2<Real> step(const Stages<Slice>& s, Real t, Vec2<Real> p, Vec2<Real>& c, double& len,
                               Rule rule = {}) const {
    const Vec2<Real> d = integrator.increment(field, s, Vec2<Real>{p.x + c.x, p.y + c.y}, t, dt);
    if constexpr (Tracked) len += length(d);
    const Vec2<Real> u{d.x + c.x, d.y + c.y}, q{p.x + u.x, p.y + u.y};
    c = {u.x - (q.x - p.x), u.y - (q.y - p.y)};
    const Vec2<Real> r = domain.apply(q, rule);
    // Wrapped (the remainder of the wrap joins c) or clamped by a wall (c goes). On the
    // device the division only where that happened; on the host selects, which vectorise.
#if defined(__CUDA_ARCH__)
    if (r.x != q.x) c.x = domain.compensation_after(q.x, r.x, c.x, domain.lo_x, domain.hi_x, rule);
    if (r.y != q.y) c.y = domain.compensation_after(q.y, r.y, c.y, domain.lo_y, domain.hi_y, rule);
#else
    const Real wx = domain.compensation_after(q.x, r.x, c.x, domain.lo_x, domain.hi_x, rule);
    const Real wy = domain.compensation_after(q.y, r.y, c.y, domain.lo_y, domain.hi_y, rule);
    c = {r.x != q.x ? wx : c.x, r.y != q.y ? wy : c.y};
#endif
    return r;
  }
  /// The owner lookup after the steps; the value transform_select collects. dest is
  /// written only where it changes: most particles stay with their owner, and their
  /// slots' 4 bytes are not stored again.
  DRIFT_INLINE int relabel(std::size_t i, int before, Vec2<Real> p) const {
    return relabel_as(i, before, grid.owner(double(p.x), double(p.y)));
  }
  DRIFT_INLINE int relabel_as(std::size_t i, int before, int d) const {
    if (skipped(before)) return -1;
    if (d != before) store_once(dest + i, d);
    return d == rank ? -1 : d;
  }

  /// An arrival at (px, py) (compensation (pcx, pcy)) moved into slot i: what
  /// operator() does for a slot that holds it and belongs to this rank, without reading
  /// the slot (ArriveThenAdvance). Its owner is always stored: the slot held a leaver's.
  DRIFT_INLINE int arrive(std::size_t i, Real px, Real py, Real pcx, Real pcy) const {
    if constexpr (Tracking == Track::at_run_time)
      return travelled ? arrive_as<true>(i, px, py, pcx, pcy) : arrive_as<false>(i, px, py, pcx, pcy);
    else
      return arrive_as<Tracking == Track::always>(i, px, py, pcx, pcy);
  }
  /// Advances slot i by the table's steps; returns its new owner if another rank's, else -1.
  DRIFT_INLINE int operator()(std::size_t i) const {
    if constexpr (Tracking == Track::at_run_time)
      return travelled ? advance_as<true>(i) : advance_as<false>(i);
    else
      return advance_as<Tracking == Track::always>(i);
  }

  /// The same as operator() over slots [first, first + m), writing its values to out[0, m),
  /// for the host (OmpBackend::transform_select): each step a loop over the slots with no
  /// loop inside, which the compiler vectorises (the block stays in cache between the
  /// steps), then the owner lookups.
  void block(std::size_t first, int m, int* out) const {
    if (travelled)
      block_tracked<true>(first, m, out);
    else
      block_tracked<false>(first, m, out);
  }

 private:
  // (The steps are written out in arrive_as and advance_as alike: each is the code measured
  // on the GPU, and a shared helper compiles both differently.)
  template <bool Tracked>
  DRIFT_INLINE int arrive_as(std::size_t i, Real px, Real py, Real pcx, Real pcy) const {
    Vec2<Real> p{px, py};
    double len = 0;
    if (cx) {
      Vec2<Real> c{pcx, pcy};
      for (int k = 0; k < steps.count; ++k) {
        p = step<Tracked>(steps.step[k], Real(steps.t[k]), p, c, len);
        update_after(i, k, p);
      }
      cx[i] = c.x;
      cy[i] = c.y;
    } else {
      for (int k = 0; k < steps.count; ++k) {
        p = step<Tracked>(steps.step[k], Real(steps.t[k]), p, len);
        update_after(i, k, p);
      }
    }
    x[i] = p.x;
    y[i] = p.y;
    if constexpr (Tracked) add_travelled(i, len);
    const int d = grid.owner(double(p.x), double(p.y));
    dest[i] = d;
    return d == rank ? -1 : d;
  }

  template <bool Tracked>
  DRIFT_INLINE int advance_as(std::size_t i) const {
    const int before = load_once(dest + i);
    const bool hole = skipped(before);
    Vec2<Real> p{load_once(x + i), load_once(y + i)};
    double len = 0;
    if (cx) {
      Vec2<Real> c{load_once(cx + i), load_once(cy + i)};
      for (int k = 0; k < steps.count; ++k) {
        p = step<Tracked>(steps.step[k], Real(steps.t[k]), p, c, len);
        if (!hole) update_after(i, k, p);
      }
      if (!hole) {
        store_once(cx + i, c.x);
        store_once(cy + i, c.y);
      }
    } else {
      for (int k = 0; k < steps.count; ++k) {
        p = step<Tracked>(steps.step[k], Real(steps.t[k]), p, len);
        if (!hole) update_after(i, k, p);
      }
    }
    if (!hole) {  // stored only where it moved: nothing of the start stays live
      store_once(x + i, p.x);
      store_once(y + i, p.y);
      if constexpr (Tracked) add_travelled(i, len);
    }
    return relabel(i, before, p);
  }

  template <bool Tracked>
  void block_tracked(std::size_t first, int m, int* out) const {
    if (domain.boundary == Boundary::periodic)
      block_as<Tracked>(first, m, out, BoundaryIs<Boundary::periodic>{});
    else if (domain.boundary == Boundary::closed)
      block_as<Tracked>(first, m, out, BoundaryIs<Boundary::closed>{});
    else
      block_as<Tracked>(first, m, out, BoundaryIs<Boundary::open>{});
  }
  /// Tracked: the distance is carried (its lengths summed per step, a vectorised loop of
  /// its own kind: the untracked loops stay as they are).
  template <bool Tracked, class Rule>
  void block_as(std::size_t first, int m, int* out, Rule rule) const {
    const AdvanceKernel self = *this;  // a local copy: the stores below cannot alias it
    Real *x = self.x, *y = self.y, *cx = self.cx, *cy = self.cy;
    int* dest = self.dest;
    std::uint64_t* tr = self.travelled;
    for (int k = 0; k < self.steps.count; ++k) {
      const Stages<Slice> s = self.steps.step[k];
      const Real t = Real(self.steps.t[k]);
      if (cx) {
#pragma omp simd
        for (int j = 0; j < m; ++j) {
          const std::size_t i = first + std::size_t(j);
          Vec2<Real> c{cx[i], cy[i]};
          double len = 0;
          const Vec2<Real> p = self.template step<Tracked>(s, t, Vec2<Real>{x[i], y[i]}, c, len, rule);
          const bool hole = self.skipped(dest[i]);
          x[i] = hole ? x[i] : p.x;
          y[i] = hole ? y[i] : p.y;
          cx[i] = hole ? cx[i] : c.x;
          cy[i] = hole ? cy[i] : c.y;
          if constexpr (Tracked) tr[i] = hole ? tr[i] : plus_length(tr[i], len);
        }
      } else {
#pragma omp simd
        for (int j = 0; j < m; ++j) {
          const std::size_t i = first + std::size_t(j);
          double len = 0;
          const Vec2<Real> p = self.template step<Tracked>(s, t, Vec2<Real>{x[i], y[i]}, len, rule);
          const bool hole = self.skipped(dest[i]);
          x[i] = hole ? x[i] : p.x;
          y[i] = hole ? y[i] : p.y;
          if constexpr (Tracked) tr[i] = hole ? tr[i] : plus_length(tr[i], len);
        }
      }
      if constexpr (detail::updates<Update>)
        for (int j = 0; j < m; ++j) {
          const std::size_t i = first + std::size_t(j);
          if (!self.skipped(dest[i])) self.update_after(i, k, Vec2<Real>{x[i], y[i]});
        }
    }
    if (self.grid.small()) {  // up to 4 ranks: the owner lookup vectorises too
#pragma omp simd
      for (int j = 0; j < m; ++j) {
        const std::size_t i = first + std::size_t(j);
        out[j] = self.relabel_as(i, dest[i], self.grid.owner_small(double(x[i]), double(y[i])));
      }
    } else {
      for (int j = 0; j < m; ++j) {
        const std::size_t i = first + std::size_t(j);
        out[j] = self.relabel(i, dest[i], Vec2<Real>{x[i], y[i]});
      }
    }
  }
};

/// Slot i when its position is not finite (v - v is NaN for NaN and the infinities), else
/// `none`; with `dest`, holes (kHole) count as finite. Reduced by the minimum, this is the
/// first such slot in one pass (a find stops early, but runs in rounds of its own).
/// Simulation looks every kNonFiniteEvery steps: a position that overflowed stays NaN or
/// infinite.
template <class Real>
struct NotFiniteSlot {
  const Real *x, *y;
  const int* dest;  ///< null: holes are looked at too
  std::size_t none;
  DRIFT_INLINE std::size_t operator()(std::size_t i) const {
    if (dest && dest[i] == kHole) return none;
    return x[i] - x[i] == Real(0) && y[i] - y[i] == Real(0) ? none : i;
  }
};

/// Looks up every particle's owner in a new grid; returns the new owner of one that now
/// belongs to another rank and -1 otherwise (Backend::transform_select counts them).
template <class Real>
struct RelabelKernel {
  const Real *x, *y;
  int* dest;
  SliceGridView grid;
  int rank;
  DRIFT_INLINE int operator()(std::size_t i) const {
    if (dest[i] == kHole) return -1;
    const int d = grid.owner(double(x[i]), double(y[i]));
    dest[i] = d;
    return d != rank ? d : -1;
  }
};

/// Creates particles [first, first + n) of the run from (seed, id).
template <class Real>
struct InitKernel {
  Real *x, *y;
  Real *cx, *cy;  ///< compensation, set to 0; null without
  std::uint64_t* id;
  int* dest;
  InitialSpec spec;
  Domain<Real> domain;
  SliceGridView grid;
  std::uint64_t first;
  DRIFT_INLINE void operator()(std::size_t i) const {
    const std::uint64_t pid = first + i;
    const Vec2<double> p0 = initial_position(spec, pid);
    const Vec2<Real> p = domain.apply(Vec2<Real>{Real(p0.x), Real(p0.y)});
    x[i] = p.x;
    y[i] = p.y;
    if (cx) {
      cx[i] = Real(0);
      cy[i] = Real(0);
    }
    id[i] = pid;
    dest[i] = grid.owner(double(p.x), double(p.y));
  }
};

}  // namespace drift
