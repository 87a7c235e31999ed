// An allocator for backend vectors whose elements need not start as anything: the
// exchange's buffers, which are written before they are read. Thrust value-initialises a
// vector's new elements (a fill kernel over all of them) unless its allocator constructs
// them itself; this one constructs nothing (Thrust's own "uninitialized_vector" example).
#pragma once

#include "drift/macros.hpp"

namespace drift {

template <class Base>
struct NoInit : Base {
  NoInit() = default;
  NoInit(const NoInit&) = default;
  NoInit& operator=(const NoInit&) = default;
  template <class Other>
  NoInit(const NoInit<Other>& o) : Base(o) {}
  template <class U>
  struct rebind {
    using other = NoInit<typename Base::template rebind<U>::other>;
  };
  /// Leaves a new element as it is: whoever uses the buffer writes it first.
  template <class T>
  DRIFT_INLINE void construct(T*) {}
};

}  // namespace drift
