// Explicit one-step integrators for dx/dt = u(x, t). Each is a small struct
// with a name (the scene's `integrator`), its formal order, a constructor from
// IntegratorParams, and `increment(field, stages, p, t, dt)` returning the
// displacement of the step (the engine adds it to the position, with
// compensated summation when the scene asks for it). `stages` holds the field frozen at the step's stage
// times t, t + dt/2 and t + dt (fields.hpp: built once per step on the host), so the classical methods pay
// nothing per particle for a time factor, and evaluate the stages near the step's start through an anchor
// (fields.hpp: `anchor_at`, `velocity_near`); methods with other stage times (Dormand-Prince) evaluate
// `field` at (x, y, t) instead.
#pragma once

#include <cmath>
#include <string>
#include <type_traits>
#include <vector>

#include "drift/fields.hpp"
#include "drift/macros.hpp"

namespace drift {

/// Numbers a scene can give an integrator.
struct IntegratorParams {
  double tolerance = 1e-8;   ///< rk45: largest local error per particle and sub-step (absolute)
  int max_substeps = 10000;  ///< rk45: sub-steps per particle and step before it gives up refining
};

/// The field frozen at the stage times of one step of size dt from t.
template <class Slice>
struct Stages {
  Slice start, half, end;
};

/// The stages of the step from t to t + dt (host side), as slices of kind K (fields.hpp).
template <class Real, class K = PlainStages, class Field>
auto make_stages(const Field& f, double t, double dt) {
  using S = decltype(stage_slice_at<Real, K>(f, t));
  return Stages<S>{stage_slice_at<Real, K>(f, t), stage_slice_at<Real, K>(f, t + 0.5 * dt),
                   stage_slice_at<Real, K>(f, t + dt)};
}

/// Whether an integrator evaluates its stages near an anchor (`velocity_near`), so that a
/// field's near slices pay off: it says so with `static constexpr bool near_stages = true`.
template <class I, class = void>
struct uses_near_stages : std::false_type {};
template <class I>
struct uses_near_stages<I, std::void_t<decltype(I::near_stages)>> : std::bool_constant<I::near_stages> {};

/// Whether an integrator takes the field at times of its own (`velocity(x, y, t)`) rather
/// than from its step's stage slices: it says so with `static constexpr bool own_times = true`.
template <class I, class = void>
struct takes_own_times : std::false_type {};
template <class I>
struct takes_own_times<I, std::void_t<decltype(I::own_times)>> : std::bool_constant<I::own_times> {};

/// Forward Euler, order 1: x' = x + dt u(x, t).
struct Euler {
  static constexpr const char* name = "euler";
  static constexpr int order = 1;
  explicit Euler(const IntegratorParams&) {}
  template <class Field, class S, class Real>
  DRIFT_INLINE Vec2<Real> increment(const Field&, const Stages<S>& f, Vec2<Real> p, Real, Real dt) const {
    const Vec2<Real> k1 = velocity_at(f.start, anchor_at(f.start, p));
    return {mul_rn(dt, k1.x), mul_rn(dt, k1.y)};  // added to the position next: not fused
  }
};

/// Heun's method (explicit trapezoid, RK2), order 2.
struct Heun {
  static constexpr const char* name = "heun";
  static constexpr int order = 2;
  static constexpr bool near_stages = true;
  explicit Heun(const IntegratorParams&) {}
  template <class Field, class S, class Real>
  DRIFT_INLINE Vec2<Real> increment(const Field&, const Stages<S>& f, Vec2<Real> p, Real, Real dt) const {
    const auto a = anchor_at(f.start, p);
    const Vec2<Real> k1 = velocity_at(f.start, a);
    const Vec2<Real> k2 = velocity_near(f.end, a, mul_rn(dt, k1.x), mul_rn(dt, k1.y));
    const Real h = dt * Real(0.5);
    return {mul_rn(h, k1.x + k2.x), mul_rn(h, k1.y + k2.y)};
  }
};

/// Classical fourth-order Runge-Kutta (paper eqs. 1-6).
struct Rk4 {
  static constexpr const char* name = "rk4";
  static constexpr int order = 4;
  static constexpr bool near_stages = true;
  explicit Rk4(const IntegratorParams&) {}
  template <class Field, class S, class Real>
  DRIFT_INLINE Vec2<Real> increment(const Field&, const Stages<S>& f, Vec2<Real> p, Real, Real dt) const {
    const Real h = dt * Real(0.5);
    const auto a = anchor_at(f.start, p);  // the stages share the start's trigonometry
    // The steps to the stages, h k1, h k2 and dt k3, straight from the slices (scaled_velocity_*).
    const Vec2<Real> d1 = scaled_velocity_at(f.start, a, h);
    const Vec2<Real> d2 = scaled_velocity_near(f.half, a, d1.x, d1.y, h);
    const Vec2<Real> d3 = scaled_velocity_near(f.half, a, d2.x, d2.y, dt);
    const Vec2<Real> k4 = velocity_near(f.end, a, d3.x, d3.y);
    // dt/6 (k1 + 2 k2 + 2 k3 + k4) = (h k1 + 2 h k2 + dt k3) / 3 + dt/6 k4; 2 h k2 is exact.
    // Constants, not dt / 6: a division costs ~10 FP64 operations on a GPU.
    const Real s = dt * Real(1.0 / 6), third = Real(1.0 / 3);
    return {fmadd(s, k4.x, third * (fmadd(Real(2), d2.x, d1.x) + d3.x)),
            fmadd(s, k4.y, third * (fmadd(Real(2), d2.y, d1.y) + d3.y))};
  }
};

/// One Dormand-Prince 5(4) step of size h from (p, t): the fifth-order displacement,
/// and its difference to the embedded fourth-order one in `err` (Dormand & Prince 1980).
template <class Field, class Real>
DRIFT_INLINE Vec2<Real> dormand_prince(const Field& f, Vec2<Real> p, Real t, Real h, Vec2<Real>* err) {
  const Vec2<Real> k1 = f.velocity(p.x, p.y, t);
  const auto at = [&](Real a1, Real a2, Real a3, Real a4, Real a5, Real a6, const Vec2<Real>& q2,
                      const Vec2<Real>& q3, const Vec2<Real>& q4, const Vec2<Real>& q5,
                      const Vec2<Real>& q6) {
    return Vec2<Real>{p.x + h * (a1 * k1.x + a2 * q2.x + a3 * q3.x + a4 * q4.x + a5 * q5.x + a6 * q6.x),
                      p.y + h * (a1 * k1.y + a2 * q2.y + a3 * q3.y + a4 * q4.y + a5 * q5.y + a6 * q6.y)};
  };
  const Vec2<Real> z{0, 0};
  Vec2<Real> q = at(Real(1.0 / 5), 0, 0, 0, 0, 0, z, z, z, z, z);
  const Vec2<Real> k2 = f.velocity(q.x, q.y, t + h * Real(1.0 / 5));
  q = at(Real(3.0 / 40), Real(9.0 / 40), 0, 0, 0, 0, k2, z, z, z, z);
  const Vec2<Real> k3 = f.velocity(q.x, q.y, t + h * Real(3.0 / 10));
  q = at(Real(44.0 / 45), Real(-56.0 / 15), Real(32.0 / 9), 0, 0, 0, k2, k3, z, z, z);
  const Vec2<Real> k4 = f.velocity(q.x, q.y, t + h * Real(4.0 / 5));
  q = at(Real(19372.0 / 6561), Real(-25360.0 / 2187), Real(64448.0 / 6561), Real(-212.0 / 729), 0, 0, k2, k3,
         k4, z, z);
  const Vec2<Real> k5 = f.velocity(q.x, q.y, t + h * Real(8.0 / 9));
  q = at(Real(9017.0 / 3168), Real(-355.0 / 33), Real(46732.0 / 5247), Real(49.0 / 176),
         Real(-5103.0 / 18656), 0, k2, k3, k4, k5, z);
  const Vec2<Real> k6 = f.velocity(q.x, q.y, t + h);
  const Real b1 = Real(35.0 / 384), b3 = Real(500.0 / 1113), b4 = Real(125.0 / 192),
             b5 = Real(-2187.0 / 6784), b6 = Real(11.0 / 84);
  const Vec2<Real> d{h * (b1 * k1.x + b3 * k3.x + b4 * k4.x + b5 * k5.x + b6 * k6.x),
                     h * (b1 * k1.y + b3 * k3.y + b4 * k4.y + b5 * k5.y + b6 * k6.y)};
  const Vec2<Real> k7 = f.velocity(p.x + d.x, p.y + d.y, t + h);
  // b - b*: the fifth- minus the embedded fourth-order weights.
  const Real e1 = Real(71.0 / 57600), e3 = Real(-71.0 / 16695), e4 = Real(71.0 / 1920),
             e5 = Real(-17253.0 / 339200), e6 = Real(22.0 / 525), e7 = Real(-1.0 / 40);
  err->x = h * (e1 * k1.x + e3 * k3.x + e4 * k4.x + e5 * k5.x + e6 * k6.x + e7 * k7.x);
  err->y = h * (e1 * k1.y + e3 * k3.y + e4 * k4.y + e5 * k5.y + e6 * k6.y + e7 * k7.y);
  return d;
}

/// Dormand-Prince's fifth-order solution with a fixed step, order 5.
struct Dp5 {
  static constexpr const char* name = "dp5";
  static constexpr int order = 5;
  static constexpr bool own_times = true;
  explicit Dp5(const IntegratorParams&) {}
  template <class Field, class S, class Real>
  DRIFT_INLINE Vec2<Real> increment(const Field& f, const Stages<S>&, Vec2<Real> p, Real t, Real dt) const {
    Vec2<Real> err;
    return dormand_prince(f, p, t, dt, &err);
  }
};

/// Adaptive Dormand-Prince 5(4): each particle crosses the global step [t, t + dt] in
/// sub-steps of its own, each accepted when the embedded error estimate is at most
/// `tolerance` (absolute, per coordinate); the sub-step grows or shrinks by
/// 0.9 (tolerance / error)^(1/5), within [0.2, 5], and starts at dt in every global
/// step, so the method keeps no state between steps (and migration carries none).
/// After `max_substeps` sub-steps the rest of the step is taken in one, unchecked.
struct Rk45 {
  static constexpr const char* name = "rk45";
  static constexpr int order = 5;
  static constexpr bool own_times = true;
  double tolerance;
  int max_substeps;
  explicit Rk45(const IntegratorParams& p) : tolerance(p.tolerance), max_substeps(p.max_substeps) {}
  template <class Field, class S, class Real>
  DRIFT_INLINE Vec2<Real> increment(const Field& f, const Stages<S>&, Vec2<Real> p0, Real t0, Real dt) const {
    const Real tol = Real(tolerance);
    Real t = t0, h = dt, left = dt;
    Vec2<Real> total{0, 0}, p = p0;  // the sub-steps' displacements summed apart from p0
    for (int n = 0; left > Real(0); ++n) {
      const bool last = n + 1 >= max_substeps;
      if (h >= left || last) h = left;
      Vec2<Real> err;
      const Vec2<Real> d = dormand_prince(f, p, t, h, &err);
      const Real e = (err.x < 0 ? -err.x : err.x) > (err.y < 0 ? -err.y : err.y)
                         ? (err.x < 0 ? -err.x : err.x)
                         : (err.y < 0 ? -err.y : err.y);
      Real grow = e > Real(0) ? Real(0.9) * std::pow(tol / e, Real(0.2)) : Real(5);
      grow = grow < Real(0.2) ? Real(0.2) : (grow > Real(5) ? Real(5) : grow);
      if (e <= tol || last) {  // accept
        total = {total.x + d.x, total.y + d.y};
        p = {p0.x + total.x, p0.y + total.y};
        t += h;
        left = (h >= left) ? Real(0) : left - h;
      }
      h *= grow;
    }
    return total;
  }
};

/// The registry of integrators: `visit` calls `f(Integrator{params})` for the one named.
template <class... Is>
struct IntegratorList {
  static std::vector<std::string> names() { return {Is::name...}; }
  template <class F>
  static bool visit(const std::string& name, const IntegratorParams& p, F&& f) {
    bool found = false;
    ((!found && name == Is::name ? (f(Is(p)), found = true) : false), ...);
    return found;
  }
};

using IntegratorTypes = IntegratorList<Euler, Heun, Rk4, Dp5, Rk45>;

}  // namespace drift
