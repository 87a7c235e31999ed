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

#include <optional>
#include <string>
#include <type_traits>
#include <utility>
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
      trig(fast, x, &sx, &cx);
      trig(fast, y, &sy, &cy);
      return pattern(a, sx, cx, sy, cy);
    }
  };
  /// The same slice for steps whose stages all lie within the reach R of the step's start
  /// (1/64 or 1/1000): sin and cos of pi x and pi y are taken once at the start (the anchor)
  /// and shifted to each stage by the angle-addition formulas (sincospi_shifted), a third of
  /// the arithmetic of new ones or less. Exact trigonometry only: fast float32 on the GPU
  /// does not use near slices (near_reach), and on the host fast is exact.
  template <Reach R>
  struct NearSlice {
    Real a;
    struct Anchor {
      Real x, y, sx, cx, sy, cy;
    };
    DRIFT_INLINE Vec2<Real> velocity(Real x, Real y) const { return Slice{a, false}.velocity(x, y); }
    DRIFT_INLINE Anchor anchor(Real x, Real y) const {
      Anchor p{x, y, 0, 0, 0, 0};
      sincospi_up_to_sign(x, &p.sx, &p.cx);
      sincospi_up_to_sign(y, &p.sy, &p.cy);
      return p;
    }
    DRIFT_INLINE Vec2<Real> velocity(const Anchor& p) const { return scaled_velocity(p, Real(1)); }
    DRIFT_INLINE Vec2<Real> velocity(const Anchor& p, Real dx, Real dy) const {
      return scaled_velocity(p, dx, dy, Real(1));
    }
    /// The velocity times `scale` (scaled_velocity_at, _near): the amplitude takes the scale,
    /// so the product costs nothing.
    DRIFT_INLINE Vec2<Real> scaled_velocity(const Anchor& p, Real scale) const {
      return pattern(a * scale, p.sx, p.cx, p.sy, p.cy);
    }
    DRIFT_INLINE Vec2<Real> scaled_velocity(const Anchor& p, Real dx, Real dy, Real scale) const {
      Real sx, cx, sy, cy;
      sincospi_shifted<R>(p.sx, p.cx, dx, &sx, &cx);
      sincospi_shifted<R>(p.sy, p.cy, dy, &sy, &cy);
      return pattern(a * scale, sx, cx, sy, cy);
    }
  };
  Slice at(double t) const { return {a_at(t), fast}; }
  template <Reach R>
  NearSlice<R> near_at(double t) const {
    return {a_at(t)};
  }
  /// The closest reach that steps of dt allow, or none: no stage moves more than dt times
  /// the largest speed (|u|, |v| <= |a| / 2 <= 1) from the step's start. Fast float32 on the
  /// GPU (`device`) keeps its __sincosf per stage, which is cheaper than the shift there.
  std::optional<Reach> near_reach(double dt, bool device) const {
    if (!(dt > 0) || (device && std::is_same<Real, float>::value && fast)) return std::nullopt;
    if (dt <= reach_limit(Reach::close)) return Reach::close;
    if (dt <= reach_limit(Reach::wide)) return Reach::wide;
    return std::nullopt;
  }

 private:
  Real a_at(double t) const { return Real(2 * std::cos(pi<double>() * t * inv_period)); }
  /// The velocity from sin and cos of pi x and pi y: seven multiplications. It depends on
  /// them only through sx sx, sx cx, sy sy and sy cy, so (sx, cx) and (sy, cy) may each come
  /// with a common sign of their own (sincospi_up_to_sign): the bits are the same.
  DRIFT_INLINE static Vec2<Real> pattern(Real a, Real sx, Real cx, Real sy, Real cy) {
    const Real t = sx * sy;
    return {-a * (t * (sx * cy)), a * (t * (cx * sy))};
  }
  DRIFT_INLINE static void trig(bool fast, Real x, Real* s, Real* c) {
    // Only float32 has a fast path; float64 keeps one code path (a second copy of
    // its trigonometry behind the branch cost it a third of its speed on the H100). The exact
    // branch keeps sincospi, not sincospi_up_to_sign: the fast float32 kernel carries it
    // untaken, and with the shorter one it ran 10 % slower on the H100 (docs/history/benchmarks-2026-12.md).
    // The near slices' anchors, the common path, take sincospi_up_to_sign.
    if (std::is_same<Real, float>::value && fast)
      fast_sincospi(x, s, c);
    else
      sincospi(x, s, c);
  }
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

/// The stages of one step evaluate a slice at points a few dt from the step's start. A
/// slice may share work between them: it gives `Anchor anchor(x, y)` (what depends only on
/// the start point), `velocity(const Anchor&)` (the velocity there) and
/// `velocity(const Anchor&, dx, dy)` (the velocity at x + dx, y + dy).
/// `anchor_at` and `velocity_near` use that when it is there and plain `velocity` when not.
template <class Real>
struct PlainAnchor {
  Real x, y;
};

namespace detail {
template <class S, class = void>
struct has_anchor : std::false_type {};
template <class S>
struct has_anchor<S, std::void_t<typename S::Anchor>> : std::true_type {};
}  // namespace detail

template <class S, class Real>
DRIFT_INLINE auto anchor_at(const S& s, Vec2<Real> p) {
  if constexpr (detail::has_anchor<S>::value)
    return s.anchor(p.x, p.y);
  else
    return PlainAnchor<Real>{p.x, p.y};
}

/// The velocity at the anchor itself.
template <class S, class A>
DRIFT_INLINE auto velocity_at(const S& s, const A& a) {
  if constexpr (detail::has_anchor<S>::value)
    return s.velocity(a);
  else
    return s.velocity(a.x, a.y);
}

/// The velocity at the anchor moved by (dx, dy).
template <class S, class A, class Real>
DRIFT_INLINE Vec2<Real> velocity_near(const S& s, const A& a, Real dx, Real dy) {
  if constexpr (detail::has_anchor<S>::value)
    return s.velocity(a, dx, dy);
  else
    return s.velocity(a.x + dx, a.y + dy);
}

namespace detail {
template <class S, class = void>
struct has_scaled_velocity : std::false_type {};
template <class S>
struct has_scaled_velocity<S, std::void_t<decltype(std::declval<const S&>().scaled_velocity(
                                  std::declval<const typename S::Anchor&>(), 1, 1, 1))>> : std::true_type {};
}  // namespace detail

/// The velocity at the anchor times `scale` (an integrator's step to its next stage), from
/// the slice itself where it gives `scaled_velocity` (a field that is an amplitude times a
/// pattern scales the amplitude, one multiplication fewer per component).
template <class S, class A, class Real>
DRIFT_INLINE Vec2<Real> scaled_velocity_at(const S& s, const A& a, Real scale) {
  if constexpr (detail::has_scaled_velocity<S>::value) {
    return s.scaled_velocity(a, scale);
  } else {
    const Vec2<Real> v = velocity_at(s, a);
    return {mul_rn(scale, v.x), mul_rn(scale, v.y)};  // added to a position next: not fused
  }
}

/// The same at the anchor moved by (dx, dy).
template <class S, class A, class Real>
DRIFT_INLINE Vec2<Real> scaled_velocity_near(const S& s, const A& a, Real dx, Real dy, Real scale) {
  if constexpr (detail::has_scaled_velocity<S>::value) {
    return s.scaled_velocity(a, dx, dy, scale);
  } else {
    const Vec2<Real> v = velocity_near(s, a, dx, dy);
    return {mul_rn(scale, v.x), mul_rn(scale, v.y)};
  }
}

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

/// A field may also give `near_at<R>(t)`, a slice with an anchor (above) that is right only
/// while each stage stays within the reach R of the step's start, and
/// `near_reach(dt, device)`, the closest reach steps of dt allow (on the device or the
/// host), if any. The engine uses it for the integrators that evaluate stages near an anchor.
namespace detail {
template <class F, class = void>
struct has_near : std::false_type {};
template <class F>
struct has_near<F, std::void_t<decltype(std::declval<const F&>().template near_at<Reach::wide>(0.0))>>
    : std::true_type {};
}  // namespace detail

/// The slices a kernel's stages use: the field's plain ones, or its near ones of reach R.
struct PlainStages {};
template <Reach R>
struct NearStages {
  static constexpr Reach reach = R;
};

/// The field frozen at time t as the slices of kind K (host side).
template <class Real, class K, class Field>
auto stage_slice_at(const Field& f, double t) {
  if constexpr (std::is_same<K, PlainStages>::value)
    return slice_at<Real>(f, t);
  else
    return f.template near_at<K::reach>(t);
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
