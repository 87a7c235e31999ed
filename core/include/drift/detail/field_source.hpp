// Where an engine's velocity field comes from: the scene's built-in field (chosen by
// field.type at run time), a user's functor given in code (drift/user_field.hpp) or a
// gridded field (grid_engine.hpp). Simulation<Real, Backend, Base> calls its source's
// `prepare(span)` before a launch of steps (LaunchSpan), then asks it to `visit`
// the field in the run's precision (`visit_at(t)` to sample it at time t); the kernels are
// the same for all.
#pragma once

#include <cstddef>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "drift/attribute_row.hpp"
#include "drift/engine.hpp"
#include "drift/fields.hpp"

namespace drift::detail {

/// What a launch of fused steps asks of its field: the times it spans, the times at which
/// it makes its stage slices (the same doubles as its StepTable's, empty when the
/// integrator chooses its own times), and the slots it advances.
struct LaunchSpan {
  double t0 = 0, t1 = 0;
  std::vector<double> stage_times;
  std::size_t slots = 0;
};

/// The built-in fields of fields.hpp, picked by name.
struct BuiltinFieldSource {
  std::string type;
  FieldParams params;
  /// Calls fn(Field<Real>{params}) for the field named `type`; false when there is none.
  template <class Real, class Fn>
  bool visit(Fn&& fn) const {
    return FieldTypes::visit<Real>(type, params, std::forward<Fn>(fn));
  }
  /// The same for sampling at time t (Engine::sample_velocity).
  template <class Real, class Fn>
  bool visit_at(double, Fn&& fn) const {
    return visit<Real>(std::forward<Fn>(fn));
  }
  /// Before a launch of steps: nothing to do (a gridded field loads its frames here, and
  /// blends them for the stage times: grid_engine.hpp).
  void prepare(const LaunchSpan&) const {}
};

template <class Real, class V>
DRIFT_INLINE Vec2<Real> as_vec2(const V& v) {
  return Vec2<Real>{Real(v.x), Real(v.y)};
}

/// A user's slice (`at(t)`'s result) with its velocity in the run's precision.
template <class Real, class S>
struct UserSlice {
  S slice;
  DRIFT_INLINE Vec2<Real> velocity(Real x, Real y) const { return as_vec2<Real>(slice.velocity(x, y)); }
};

/// Whether F gives its frozen slice for the run's precision: `template <class Real> Slice<Real>
/// at(double t) const`.
template <class F, class Real, class = void>
struct has_real_at : std::false_type {};
template <class F, class Real>
struct has_real_at<F, Real, std::void_t<decltype(std::declval<const F&>().template at<Real>(0.0))>>
    : std::true_type {};

/// How a user's field gives its frozen slice: not at all (FrozenField does), `at(t)`, or
/// `at<Real>(t)`.
template <class Real, class F>
constexpr int user_slice_kind = has_real_at<F, Real>::value ? 2 : has_at<F>::value ? 1 : 0;

/// A user's field in the run's precision: `velocity(x, y, t)` is called with Real
/// arguments and its result (anything with .x and .y) converted to Vec2<Real>, so one
/// functor serves float64 and float32 runs (a velocity written for double only is called
/// with the float arguments promoted). The frozen slice is kept when the field gives one.
template <class Real, class F, int Kind = user_slice_kind<Real, F>>
struct UserField {
  F field;
  DRIFT_INLINE Vec2<Real> velocity(Real x, Real y, Real t) const {
    return as_vec2<Real>(field.velocity(x, y, t));
  }
};
template <class Real, class F>
struct UserField<Real, F, 1> {
  F field;
  DRIFT_INLINE Vec2<Real> velocity(Real x, Real y, Real t) const {
    return as_vec2<Real>(field.velocity(x, y, t));
  }
  auto at(double t) const { return UserSlice<Real, decltype(field.at(t))>{field.at(t)}; }
};
template <class Real, class F>
struct UserField<Real, F, 2> {
  F field;
  DRIFT_INLINE Vec2<Real> velocity(Real x, Real y, Real t) const {
    return as_vec2<Real>(field.velocity(x, y, t));
  }
  auto at(double t) const {
    using S = decltype(field.template at<Real>(t));
    return UserSlice<Real, S>{field.template at<Real>(t)};
  }
};

/// A user's functor; replaced between steps with `set` (FieldEngine::set_field).
template <class F>
struct UserFieldSource {
  F field;
  template <class Real, class Fn>
  bool visit(Fn&& fn) const {
    fn(UserField<Real, F>{field});
    return true;
  }
  template <class Real, class Fn>
  bool visit_at(double, Fn&& fn) const {
    return visit<Real>(std::forward<Fn>(fn));
  }
  void prepare(const LaunchSpan&) const {}
};

/// The interface an engine of built-in fields implements, with its source.
class BuiltinEngineBase : public Engine {
 public:
  using Source = BuiltinFieldSource;
  using Update = NoUpdate;  ///< user attributes stay as they start

 protected:
  explicit BuiltinEngineBase(Source s) : source_(std::move(s)) {}
  Update user_update() const { return {}; }
  Source source_;
};

/// The interface an engine of a user's field implements (FieldEngine<F>), with its source
/// and the user's update of the user attributes (U; NoUpdate: none).
template <class F, class U = NoUpdate>
class UserEngineBase : public FieldEngine<F> {
 public:
  using Source = UserFieldSource<F>;
  using Update = U;
  void set_field(const F& f) override { source_.field = f; }
  const F& field() const override { return source_.field; }

 protected:
  explicit UserEngineBase(Source s, U u = {}) : source_(std::move(s)), update_(u) {}
  const U& user_update() const { return update_; }
  Source source_;
  U update_;
};

}  // namespace drift::detail
