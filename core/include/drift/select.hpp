// What the backends' selections (Backend::select, Backend::transform_select) need beside
// the kernel: which slot an index's key names. A selection runs f(i) for every index i of
// a launch and keeps, for each i where f returns an owner d >= 0, the key
// (d << shift | slot(i)). One selection may span several launches in two parts
// (select_begin(), then select() as often as needed, then selected(), which waits once for
// both parts' counts): the advance of the particles that stayed, and in the second part
// the advance of the arrivals of an exchange that completed behind it.
#pragma once

#include <cstddef>

#include "drift/macros.hpp"

namespace drift {

/// The slot of index i is i: a launch over the store's slots [0, n).
struct SlotIsIndex {
  DRIFT_INLINE std::size_t operator()(std::size_t i) const { return i; }
};

/// A kernel run over other slots than [0, n) that a first step fills: index i runs
/// unpack(i), which writes what goes into slot(i) (an arrival of an exchange), then
/// k(slot(i)) in the same thread, which reads it back from the cache instead of a second
/// launch reading it from memory (Backend::select is given the same `slot`, so that the
/// key names the slot).
template <class Unpack, class K, class Slot>
struct UnpackThenAdvance {
  Unpack unpack;
  K k;
  Slot slot;
  DRIFT_INLINE int operator()(std::size_t i) const {
    unpack(i);
    return k(slot(i));
  }
};

}  // namespace drift
