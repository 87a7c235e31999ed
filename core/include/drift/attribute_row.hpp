// Your own per-particle update of user attributes: a functor compiled in your translation
// unit and run on the backend after every step of every particle, as a user field is
// (drift/user_field.hpp; docs/PARTICLES.md shows a whole program). An update is a copyable
// struct with
//   template <class Real>
//   DRIFT_INLINE void update(drift::AttributeRow a, drift::Vec2<Real> p, double t, double dt) const;
// called with the particle's position p after the step (walls and wraps applied), the
// time t there and the step dt. It reads and writes the particle's user attributes
// through `a`, by their index: the order of the [[attribute]] tables (Scene::user_attributes).
//   a.get<double>(0), a.set(0, c * std::exp(-k * dt))
// Read and write each attribute in the type it was declared with (float64: double,
// float32: float, int64: std::int64_t, int32: std::int32_t).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "drift/domain.hpp"
#include "drift/macros.hpp"

namespace drift {

/// One particle's user attributes in the store, for an update functor.
class AttributeRow {
 public:
  /// `col` points at the first user attribute's column of the store's column table.
  DRIFT_INLINE AttributeRow(std::uint64_t* const* col, std::size_t slot) : col_(col), slot_(slot) {}
  /// Attribute k's value (T: its declared type; its bytes are the word's low bytes).
  template <class T>
  DRIFT_INLINE T get(int k) const {
    static_assert(sizeof(T) <= 8 && std::is_trivially_copyable<T>::value, "an attribute is one 64-bit word");
    const std::uint64_t w = col_[k][slot_];
    T v;
    std::memcpy(&v, &w, sizeof v);
    return v;
  }
  /// Sets attribute k to v (T: its declared type; the word's other bytes become 0).
  template <class T>
  DRIFT_INLINE void set(int k, T v) const {
    static_assert(sizeof(T) <= 8 && std::is_trivially_copyable<T>::value, "an attribute is one 64-bit word");
    std::uint64_t w = 0;
    std::memcpy(&w, &v, sizeof v);
    col_[k][slot_] = w;
  }

 private:
  std::uint64_t* const* col_;
  std::size_t slot_;
};

/// The update of a run whose user attributes stay as they start (the built-in engines').
struct NoUpdate {
  template <class Real>
  DRIFT_INLINE void update(AttributeRow, Vec2<Real>, double, double) const {}
};

namespace detail {
template <class U>
constexpr bool updates = !std::is_same<U, NoUpdate>::value;
}  // namespace detail

}  // namespace drift
