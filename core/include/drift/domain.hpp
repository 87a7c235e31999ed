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
enum class Boundary { periodic, closed };

/// An axis-aligned box [lo_x, hi_x] x [lo_y, hi_y] with its boundary rule.
template <class Real>
struct Domain {
  Real lo_x, lo_y, hi_x, hi_y;
  Boundary boundary;

  /// Maps a position after a step back into the box according to the boundary rule.
  DRIFT_INLINE Vec2<Real> apply(Vec2<Real> p) const {
    if (boundary == Boundary::periodic) {
      p.x = wrap(p.x, lo_x, hi_x);
      p.y = wrap(p.y, lo_y, hi_y);
    } else {
      p.x = p.x < lo_x ? lo_x : (p.x > hi_x ? hi_x : p.x);
      p.y = p.y < lo_y ? lo_y : (p.y > hi_y ? hi_y : p.y);
    }
    return p;
  }

  /// What the boundary rule did to the position q, as a change of a compensated
  /// position's compensation c (Kahan summation, simulation.hpp). Periodic: the wrap
  /// moved q by whole periods plus whatever it rounded away, and that remainder goes
  /// into c (for a particle a hair below lo the image rounds to lo itself, and without
  /// this a particle creeping across lo in steps below float spacing would stick there
  /// until its velocity turns). Closed: the particle was stopped at the wall; its
  /// compensation goes.
  DRIFT_INLINE Real compensation_after(Real q, Real r, Real c, Real lo, Real hi) const {
    if (boundary != Boundary::periodic) return Real(0);
    const Real len = hi - lo, d = q - r;
    return c + (d - len * std::round(d / len));
  }

  /// Periodic image of v in [lo, hi); exact (untouched) for values already inside.
  DRIFT_INLINE static Real wrap(Real v, Real lo, Real hi) {
    if (v >= lo && v < hi) return v;
    const Real len = hi - lo;
    v -= len * std::floor((v - lo) / len);
    // Roundoff can land exactly on hi (or a hair below lo): keep the half-open interval.
    if (v >= hi || v < lo) v = lo;
    return v;
  }
};

}  // namespace drift
