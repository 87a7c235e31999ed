// Built-in fields written again as a user writes a field (drift/user_field.hpp), with the
// same arithmetic: `drift bench step --field user-rotation` and `user-vortex` time the user
// door against the built-in one, and the tests compare their bits.
#pragma once

#include <cmath>

#include "drift/fields.hpp"

namespace drift::app {

/// The paper's vortex (eqs. 23-24) with its frozen slice: VortexField's exact slice (its
/// near slices, for steps of 1/64 and less, are the built-in field's own).
struct UserVortex {
  double inv_period = 1.0 / 8.0;
  template <class Real>
  struct Slice {
    Real a;
    DRIFT_INLINE Vec2<Real> velocity(Real x, Real y) const {
      Real sx, cx, sy, cy;
      sincospi(x, &sx, &cx);
      sincospi(y, &sy, &cy);
      const Real t = sx * sy;
      return {-a * (t * (sx * cy)), a * (t * (cx * sy))};
    }
  };
  template <class Real>
  DRIFT_INLINE Vec2<Real> velocity(Real x, Real y, Real t) const {
    Real st, ct;
    sincospi(t * Real(inv_period), &st, &ct);
    return Slice<Real>{Real(2) * ct}.velocity(x, y);
  }
  template <class Real>
  Slice<Real> at(double t) const {
    return {Real(2 * std::cos(pi<double>() * t * inv_period))};
  }
};

/// The uniform rotation of the velocity (eqs. 25-26), as RotationField.
struct UserRotation {
  double amplitude = 1.0, inv_period = 1.0 / 8.0;
  template <class Real>
  struct Slice {
    Real u, v;
    DRIFT_INLINE Vec2<Real> velocity(Real, Real) const { return {u, v}; }
  };
  template <class Real>
  DRIFT_INLINE Vec2<Real> velocity(Real, Real, Real t) const {
    Real s, c;
    sincospi(t * Real(inv_period), &s, &c);
    const Real a = Real(amplitude);
    return {-a * c, a * s};
  }
  template <class Real>
  Slice<Real> at(double t) const {
    const double w = pi<double>() * t * inv_period;
    return {Real(-amplitude * std::cos(w)), Real(amplitude * std::sin(w))};
  }
};

}  // namespace drift::app
