// Explicit one-step integrators for dx/dt = u(x, t). Each is a stateless
// struct with a name (the scene's `integrator`), its formal order, and
// `step(stages, p, dt)` returning the new position. `stages` holds the field
// frozen at the step's stage times t, t + dt/2 and t + dt (fields.hpp: built
// once per step on the host), so time-dependent fields are integrated at the
// right order and their time factors cost nothing per particle.
#pragma once

#include <string>
#include <vector>

#include "drift/fields.hpp"
#include "drift/macros.hpp"

namespace drift {

/// The field frozen at the stage times of one step of size dt from t.
template <class Slice>
struct Stages {
  Slice start, half, end;
};

/// The stages of the step from t to t + dt (host side).
template <class Real, class Field>
auto make_stages(const Field& f, double t, double dt) {
  using S = decltype(slice_at<Real>(f, t));
  return Stages<S>{slice_at<Real>(f, t), slice_at<Real>(f, t + 0.5 * dt), slice_at<Real>(f, t + dt)};
}

/// Forward Euler, order 1: x' = x + dt u(x, t).
struct Euler {
  static constexpr const char* name = "euler";
  static constexpr int order = 1;
  template <class S, class Real>
  DRIFT_INLINE static Vec2<Real> step(const Stages<S>& f, Vec2<Real> p, Real dt) {
    const Vec2<Real> k1 = f.start.velocity(p.x, p.y);
    return {p.x + dt * k1.x, p.y + dt * k1.y};
  }
};

/// Heun's method (explicit trapezoid, RK2), order 2.
struct Heun {
  static constexpr const char* name = "heun";
  static constexpr int order = 2;
  template <class S, class Real>
  DRIFT_INLINE static Vec2<Real> step(const Stages<S>& f, Vec2<Real> p, Real dt) {
    const Vec2<Real> k1 = f.start.velocity(p.x, p.y);
    const Vec2<Real> k2 = f.end.velocity(p.x + dt * k1.x, p.y + dt * k1.y);
    const Real h = dt * Real(0.5);
    return {p.x + h * (k1.x + k2.x), p.y + h * (k1.y + k2.y)};
  }
};

/// Classical fourth-order Runge-Kutta (paper eqs. 1-6).
struct Rk4 {
  static constexpr const char* name = "rk4";
  static constexpr int order = 4;
  template <class S, class Real>
  DRIFT_INLINE static Vec2<Real> step(const Stages<S>& f, Vec2<Real> p, Real dt) {
    const Real h = dt * Real(0.5);
    const Vec2<Real> k1 = f.start.velocity(p.x, p.y);
    const Vec2<Real> k2 = f.half.velocity(p.x + h * k1.x, p.y + h * k1.y);
    const Vec2<Real> k3 = f.half.velocity(p.x + h * k2.x, p.y + h * k2.y);
    const Vec2<Real> k4 = f.end.velocity(p.x + dt * k3.x, p.y + dt * k3.y);
    const Real s = dt / Real(6);
    return {p.x + s * (k1.x + Real(2) * (k2.x + k3.x) + k4.x),
            p.y + s * (k1.y + Real(2) * (k2.y + k3.y) + k4.y)};
  }
};

/// The registry of integrators: `visit` calls `f(Integrator{})` for the one named.
template <class... Is>
struct IntegratorList {
  static std::vector<std::string> names() { return {Is::name...}; }
  template <class F>
  static bool visit(const std::string& name, F&& f) {
    bool found = false;
    ((!found && name == Is::name ? (f(Is{}), found = true) : false), ...);
    return found;
  }
};

using IntegratorTypes = IntegratorList<Euler, Heun, Rk4>;

}  // namespace drift
