// Velocity fields: device functors with `velocity(x, y, t)`.
//
// A field is a small copyable struct with
//   static constexpr const char* name;           // the scene's `field.type`
//   explicit Field(const FieldParams&);           // host-side construction
//   Vec2<Real> velocity(Real x, Real y, Real t) const;  // host and device
// and an entry in `FieldTypes` at the bottom of this file. Nothing else in the
// code base needs to change to add one (docs/FIELDS.md walks through it).
//
// A field may also give `Slice at(double t) const`: the field frozen at time t,
// with `velocity(x, y)`. The engine builds the slices of a step's stage times
// once on the host, so a time factor such as cos(pi t / T) is evaluated once per
// stage for all particles instead of once per particle. Fields without `at`
// are frozen generically (`FrozenField`).
#pragma once

#include <string>
#include <type_traits>
#include <vector>

#include "drift/macros.hpp"

namespace drift {

/// Numbers a scene can give a field; each field reads the ones it documents.
struct FieldParams {
  double u = 1.0;          ///< uniform: x velocity
  double v = 1.0;          ///< uniform: y velocity
  double period = 8.0;     ///< vortex / rotation: T in the time factor cos(pi t / T)
  double amplitude = 1.0;  ///< rotation: speed |u|
  bool fast_math = false;  ///< field.math = "fast": the GPU's fast float32 trigonometry (vortex)
};

/// Constant velocity (paper §3): u(x, y, t) = (u, v).
template <class Real>
struct UniformField {
  static constexpr const char* name = "uniform";
  Real u, v;
  explicit UniformField(const FieldParams& p) : u(Real(p.u)), v(Real(p.v)) {}
  DRIFT_INLINE Vec2<Real> velocity(Real, Real, Real) const { return {u, v}; }
  struct Slice {
    Real u, v;
    DRIFT_INLINE Vec2<Real> velocity(Real, Real) const { return {u, v}; }
  };
  Slice at(double) const { return {u, v}; }
};

/// Single-vortex deformation (paper eqs. 23-24), on [0,1]^2:
///   u = -2 cos(pi t/T) sin^2(pi x) sin(pi y) cos(pi y)
///   v =  2 cos(pi t/T) sin(pi x) cos(pi x) sin^2(pi y)
/// Divergence-free, zero normal velocity on the walls of [0,1]^2; the flow
/// reverses at t = T/2, so the particles return to their start at t = T.
template <class Real>
struct VortexField {
  static constexpr const char* name = "vortex";
  double inv_period;
  bool fast;
  explicit VortexField(const FieldParams& p) : inv_period(1.0 / p.period), fast(p.fast_math) {}
  DRIFT_INLINE Vec2<Real> velocity(Real x, Real y, Real t) const {
    Real st, ct;
    sincospi(t * Real(inv_period), &st, &ct);
    return Slice{Real(2) * ct, fast}.velocity(x, y);
  }
  /// The field at one time: a = 2 cos(pi t / T) times the steady pattern.
  struct Slice {
    Real a;
    bool fast;  ///< the same for every particle: a branch without divergence
    DRIFT_INLINE Vec2<Real> velocity(Real x, Real y) const {
      Real sx, cx, sy, cy;
      // Only float32 has a fast path; float64 keeps one code path (a second copy of
      // its trigonometry behind the branch cost it a third of its speed on the H100).
      if (std::is_same<Real, float>::value && fast) {
        fast_sincospi(x, &sx, &cx);
        fast_sincospi(y, &sy, &cy);
      } else {
        sincospi(x, &sx, &cx);
        sincospi(y, &sy, &cy);
      }
      return {-a * sx * sx * sy * cy, a * sx * cx * sy * sy};
    }
  };
  Slice at(double t) const { return {Real(2 * std::cos(pi<double>() * t * inv_period)), fast}; }
};

/// Uniform rotation of the velocity vector (paper eqs. 25-26):
///   u = -A cos(pi t/T),  v = A sin(pi t/T)
/// Exact path: x = x0 - A (T/pi) sin(pi t/T), y = y0 + A (T/pi)(1 - cos(pi t/T)).
template <class Real>
struct RotationField {
  static constexpr const char* name = "rotation";
  double amplitude, inv_period;
  explicit RotationField(const FieldParams& p) : amplitude(p.amplitude), inv_period(1.0 / p.period) {}
  DRIFT_INLINE Vec2<Real> velocity(Real, Real, Real t) const {
    Real s, c;
    sincospi(t * Real(inv_period), &s, &c);
    const Real amplitude = Real(this->amplitude);
    return {-amplitude * c, amplitude * s};
  }
  /// Uniform in space: the slice is the velocity itself.
  struct Slice {
    Real u, v;
    DRIFT_INLINE Vec2<Real> velocity(Real, Real) const { return {u, v}; }
  };
  Slice at(double t) const {
    const double w = pi<double>() * t * inv_period;
    return {Real(-amplitude * std::cos(w)), Real(amplitude * std::sin(w))};
  }
};

/// Any field frozen at time t, for fields that do not give their own `at`.
template <class Field, class Real>
struct FrozenField {
  Field field;
  Real t;
  DRIFT_INLINE Vec2<Real> velocity(Real x, Real y) const { return field.velocity(x, y, t); }
};

namespace detail {
template <class F, class = void>
struct has_at : std::false_type {};
template <class F>
struct has_at<F, std::void_t<decltype(std::declval<const F&>().at(0.0))>> : std::true_type {};
}  // namespace detail

/// The field frozen at time t (host side): its own slice when it has one.
template <class Real, class Field>
auto slice_at(const Field& f, double t) {
  if constexpr (detail::has_at<Field>::value)
    return f.at(t);
  else
    return FrozenField<Field, Real>{f, Real(t)};
}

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
