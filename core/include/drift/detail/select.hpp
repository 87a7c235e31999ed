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

/// A kernel run over other slots than [0, n) that a first step fills: index i reads
/// arrival i of an exchange (unpack.read(i)), writes its id into slot(i) and has k advance
/// it from the record's position straight into its slot (k.arrive), in the same thread:
/// its position is stored once and never read back (Backend::select is given the same
/// `slot`, so that the key names the slot). The same slots as unpack(i) followed by
/// k(slot(i)).
template <class Unpack, class K, class Slot>
struct ArriveThenAdvance {
  static constexpr int min_blocks_per_sm = K::min_blocks_per_sm;
  Unpack unpack;
  K k;
  Slot slot;
  DRIFT_INLINE int operator()(std::size_t i) const {
    const auto a = unpack.read(i);
    const std::size_t j = slot(i);
    unpack.id[j] = a.id;
    unpack.carry(i, j);
    return k.arrive(j, a.x, a.y, a.cx, a.cy);
  }
};

}  // namespace drift
