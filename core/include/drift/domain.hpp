// The simulation box and what its walls do to a particle.
#pragma once

#include <cmath>

#include "drift/macros.hpp"

namespace drift {

/// A rectangle [lo_x, hi_x) x [lo_y, hi_y) in float64 (subdomains, the domain itself).
struct Box {
  double lo_x, lo_y, hi_x, hi_y;
};

/// Wall behaviour of the box.
///  periodic: a particle leaving one side re-enters on the other (x -> lo + (x-lo) mod L).
///  closed:   the walls are impermeable; the fields meant for closed boxes (vortex) have
///            zero normal velocity there, so only roundoff or a too-large dt pushes a
///            particle outside, and it is put back on the nearest point of the wall
///            (clamped). No particle is ever lost or leaves the box.
///  open:     nothing stops a particle; one outside the box at the end of a block of
///            steps (each step, with migration.exchange_every = 1) is removed from the run.
enum class Boundary { periodic, closed, open };

/// Which boundary rule a call applies: the domain's own, read at run time (AnyBoundary: one
/// copy of the code that calls it, as a GPU kernel wants), or one fixed at compile time
/// (BoundaryIs<B>: a loop the host compiler vectorises cannot hold a select on a value that
/// is the same in every lane).
struct AnyBoundary {};
template <Boundary B>
struct BoundaryIs {};

/// An axis-aligned box [lo_x, hi_x] x [lo_y, hi_y] with its boundary rule.
template <class Real>
struct Domain {
  Real lo_x, lo_y, hi_x, hi_y;
  Boundary boundary;

  /// Whether p lies in the box (edges included): what an open boundary keeps.
  DRIFT_INLINE bool contains(Vec2<Real> p) const { return p.x >= lo_x && p.x <= hi_x && p.y >= lo_y && p.y <= hi_y; }

  /// Maps a position after a step back into the box according to the boundary rule.
  DRIFT_INLINE Vec2<Real> apply(Vec2<Real> p, AnyBoundary = {}) const {
    return boundary == Boundary::periodic ? apply(p, BoundaryIs<Boundary::periodic>{})
           : boundary == Boundary::closed ? apply(p, BoundaryIs<Boundary::closed>{})
                                          : p;
  }
  template <Boundary B>
  DRIFT_INLINE Vec2<Real> apply(Vec2<Real> p, BoundaryIs<B>) const {
    if constexpr (B == Boundary::periodic)
      return {wrap(p.x, lo_x, hi_x), wrap(p.y, lo_y, hi_y)};
    else if constexpr (B == Boundary::closed)
      return {clamp(p.x, lo_x, hi_x), clamp(p.y, lo_y, hi_y)};
    else
      return p;
  }

  /// What the boundary rule did to the position q, as a change of a compensated
  /// position's compensation c (Kahan summation, simulation.hpp). Periodic: the wrap
  /// moved q by k whole periods, and its image r rounds q - k len; what that rounding
  /// lost goes into c, so that r + c' = q + c - k len to the pair's precision (for a
  /// particle a hair below lo the image rounds to lo itself, k = 0, and without this a
  /// particle creeping across lo in steps below float spacing would stick there until
  /// its velocity turns). Closed: the particle was stopped at the wall; its
  /// compensation goes. Open: nothing moved the particle (r == q), and c stays.
  DRIFT_INLINE Real compensation_after(Real q, Real r, Real c, Real lo, Real hi, AnyBoundary = {}) const {
    return boundary == Boundary::periodic
               ? compensation_after(q, r, c, lo, hi, BoundaryIs<Boundary::periodic>{})
           : boundary == Boundary::closed ? compensation_after(q, r, c, lo, hi, BoundaryIs<Boundary::closed>{})
                                          : c;
  }
  template <Boundary B>
  DRIFT_INLINE Real compensation_after(Real q, Real r, Real c, Real lo, Real hi, BoundaryIs<B>) const {
    if constexpr (B == Boundary::periodic) {
      const Real len = hi - lo;
      // k len is exact for one period, the only case a step shorter than a period gives.
      const Real shift = len * std::round((q - r) / len);
      // q - shift = s + e exactly (Knuth's two-sum); r and s differ by at most the image's
      // own rounding, so s - r is exact too.
      const Real s = q - shift, b = s - q;
      const Real e = (q - (s - b)) + (-shift - b);
      return c + ((s - r) + e);
    } else if constexpr (B == Boundary::closed) {
      return Real(0);
    } else {
      return c;
    }
  }

  /// v put back on [lo, hi]: a max, then a min, in the form of the host's vector max and min
  /// instructions (NaN and signed zeros as the selects would give them).
  DRIFT_INLINE static Real clamp(Real v, Real lo, Real hi) {
    const Real above = lo > v ? lo : v;
    return hi < above ? hi : above;
  }

  /// Periodic image of v in [lo, hi); exact (untouched) for values already inside.
  DRIFT_INLINE static Real wrap(Real v, Real lo, Real hi) {
#if defined(__CUDA_ARCH__)
    if (v >= lo && v < hi) return v;  // most particles: no division on the device
#endif
    // The rest without branches (selects), so that loops over particles vectorise on the host,
    // by the period's reciprocal (one division a launch, not one a particle: on the host
    // every particle computes the image, which the select then drops for those inside).
    const Real len = hi - lo;
    const Real w = v - len * std::floor((v - lo) * (Real(1) / len));
    // Roundoff can land exactly on hi (or a hair below lo): keep the half-open interval.
    const Real image = w >= hi || w < lo ? lo : w;
    return v >= lo && v < hi ? v : image;
  }
};

}  // namespace drift
