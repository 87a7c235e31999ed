// Velocity fields: device functors with `velocity(x, y, t)`.
//
// A field is a small copyable struct with
//   static constexpr const char* name;           // the scene's `field.type`
//   explicit Field(const FieldParams&);           // host-side construction
//   Vec2<Real> velocity(Real x, Real y, Real t) const;  // host and device
// and an entry in `FieldTypes` at the bottom of this file. Nothing else in the
// code base needs to change to add one (docs/FIELDS.md walks through it).
#pragma once

#include <string>
#include <vector>

#include "drift/macros.hpp"

namespace drift {

/// Numbers a scene can give a field; each field reads the ones it documents.
struct FieldParams {
  double u = 1.0;          ///< uniform: x velocity
  double v = 1.0;          ///< uniform: y velocity
  double period = 8.0;     ///< vortex / rotation: T in the time factor cos(pi t / T)
  double amplitude = 1.0;  ///< rotation: speed |u|
};

/// Constant velocity (paper §3): u(x, y, t) = (u, v).
template <class Real>
struct UniformField {
  static constexpr const char* name = "uniform";
  Real u, v;
  explicit UniformField(const FieldParams& p) : u(Real(p.u)), v(Real(p.v)) {}
  DRIFT_INLINE Vec2<Real> velocity(Real, Real, Real) const { return {u, v}; }
};

/// Single-vortex deformation (paper eqs. 23-24), on [0,1]^2:
///   u = -2 cos(pi t/T) sin^2(pi x) sin(pi y) cos(pi y)
///   v =  2 cos(pi t/T) sin(pi x) cos(pi x) sin^2(pi y)
/// Divergence-free, zero normal velocity on the walls of [0,1]^2; the flow
/// reverses at t = T/2, so the particles return to their start at t = T.
template <class Real>
struct VortexField {
  static constexpr const char* name = "vortex";
  Real inv_period;
  explicit VortexField(const FieldParams& p) : inv_period(Real(1.0 / p.period)) {}
  DRIFT_INLINE Vec2<Real> velocity(Real x, Real y, Real t) const {
    Real sx, cx, sy, cy, st, ct;
    sincospi(x, &sx, &cx);
    sincospi(y, &sy, &cy);
    sincospi(t * inv_period, &st, &ct);
    const Real a = Real(2) * ct;
    return {-a * sx * sx * sy * cy, a * sx * cx * sy * sy};
  }
};

/// Uniform rotation of the velocity vector (paper eqs. 25-26):
///   u = -A cos(pi t/T),  v = A sin(pi t/T)
/// Exact path: x = x0 - A (T/pi) sin(pi t/T), y = y0 + A (T/pi)(1 - cos(pi t/T)).
template <class Real>
struct RotationField {
  static constexpr const char* name = "rotation";
  Real amplitude, inv_period;
  explicit RotationField(const FieldParams& p)
      : amplitude(Real(p.amplitude)), inv_period(Real(1.0 / p.period)) {}
  DRIFT_INLINE Vec2<Real> velocity(Real, Real, Real t) const {
    Real s, c;
    sincospi(t * inv_period, &s, &c);
    return {-amplitude * c, amplitude * s};
  }
};

/// The registry of fields: `visit` calls `f(Field{params})` for the one named.
template <template <class> class... Fs>
struct FieldList {
  static std::vector<std::string> names() { return {Fs<double>::name...}; }
  template <class Real, class F>
  static bool visit(const std::string& type, const FieldParams& p, F&& f) {
    bool found = false;
    ((!found && type == Fs<Real>::name ? (f(Fs<Real>(p)), found = true) : false), ...);
    return found;
  }
};

using FieldTypes = FieldList<UniformField, VortexField, RotationField>;

}  // namespace drift
