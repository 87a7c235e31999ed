// The exchange's per-particle kernels, written once for both backends: finding the
// leavers (IsLeaver, OwnerBins, IsOwner), packing them into records (PackOne, PackSorted), writing the
// arrivals into their slots (UnpackOne) and where those slots are (Arrivals). Migrator
// (migration.hpp) launches them.
#pragma once

#include <cstddef>
#include <cstdint>

#include "drift/macros.hpp"
#include "drift/detail/particles.hpp"

namespace drift {

namespace detail {

struct IsLeaver {
  int rank;
  DRIFT_INLINE bool operator()(int d) const { return d != rank && d != kHole; }
};

/// The leavers' owners as a histogram's bin map (Backend::histogram): a leaver counts in
/// the bin of its owner (an owner outside [0, ranks) in none, so that the total tells).
struct OwnerBins {
  const int* dest;
  int rank, ranks;
  template <class Emit>
  DRIFT_INLINE void operator()(std::size_t i, Emit&& emit) const {
    const int d = dest[i];
    if (d != rank && d >= 0 && d < ranks) emit(d);
  }
};

/// Whether a slot's owner is `owner`.
struct IsOwner {
  int owner;
  DRIFT_INLINE bool operator()(int d) const { return d == owner; }
};

/// Packs slot idx[k] into record k - first of `out` (the scan's way).
template <class Real>
struct PackOne {
  const std::uint32_t* idx;
  const Real *x, *y, *cx, *cy;  ///< cx, cy null without compensation
  const std::uint64_t* id;
  PackedRecord<Real> rec;
  std::uint64_t* out;
  std::size_t first = 0;
  CarriedColumns carried{};
  DRIFT_INLINE void operator()(std::size_t k) const {
    const std::uint32_t i = idx[k];
    rec.put(out, k - first, x[i], y[i], cx ? cx[i] : Real(0), cy ? cy[i] : Real(0), id[i]);
    if (rec.carried) rec.put_carried(out, k - first, carried, i);
  }
};

/// How many leavers or arrivals ahead the host's gather and unpack ask for the slots'
/// cache lines: one thread walks many of them, each on other lines of four arrays.
inline constexpr std::size_t kHostPrefetch = 8;

/// Packs the leaver of sorted key k (owner << shift | slot), marks its slot a hole (and
/// lists it as hole k), and writes the offsets of the owners' runs (the first key of
/// each owner; `ranks` + 1 entries).
template <class Real>
struct PackSorted {
  const std::uint64_t* keys;
  std::size_t n;
  int ranks;
  const Real *x, *y, *cx, *cy;  ///< cx, cy null without compensation
  const std::uint64_t* id;
  int* dest;
  PackedRecord<Real> rec;
  std::uint64_t* out;
  int* offsets;
  std::uint32_t* holes;
  int shift;  ///< keys are (owner << shift | slot)
  CarriedColumns carried{};
  DRIFT_INLINE void operator()(std::size_t k) const {
    const std::uint64_t key = keys[k];
    const std::uint32_t i = std::uint32_t(key & ((std::uint64_t(1) << shift) - 1));
    const int d = int(key >> shift);
#if !defined(__CUDA_ARCH__)
    if (k + kHostPrefetch < n) {
      const std::uint32_t j = std::uint32_t(keys[k + kHostPrefetch] & ((std::uint64_t(1) << shift) - 1));
      __builtin_prefetch(x + j);
      __builtin_prefetch(y + j);
      __builtin_prefetch(id + j);
      __builtin_prefetch(dest + j, 1);
    }
#endif
    rec.put(out, k, x[i], y[i], cx ? cx[i] : Real(0), cy ? cy[i] : Real(0), id[i]);
    if (rec.carried) rec.put_carried(out, k, carried, i);
    dest[i] = kHole;
    holes[k] = i;
    const int before = k == 0 ? -1 : int(keys[k - 1] >> shift);
    for (int r = before + 1; r <= d; ++r) offsets[r] = int(k);
    if (k + 1 == n)
      for (int r = d + 1; r <= ranks; ++r) offsets[r] = int(n);
  }
};

/// One arrival as its record holds it.
template <class Real>
struct Arrival {
  Real x, y, cx, cy;  ///< cx, cy 0 without compensation
  std::uint64_t id;
};

/// Writes arrival i (record i - first of `in`) into its slot (Slots: Arrivals, which
/// holds their count).
template <class Real, class Slots>
struct UnpackOne {
  const std::uint64_t* in;
  PackedRecord<Real> rec;
  Real *x, *y, *cx, *cy;  ///< cx, cy null without compensation
  std::uint64_t* id;
  int* dest;
  Slots slots;
  int rank;
  std::size_t first = 0;
  CarriedColumns carried{};
  /// Arrival i's carried words into slot j.
  DRIFT_INLINE void carry(std::size_t i, std::size_t j) const {
    if (rec.carried) rec.get_carried(in, i - first, carried, j);
  }
  /// Arrival i's record; on the host the slots a few arrivals ahead are prefetched too.
  DRIFT_INLINE Arrival<Real> read(std::size_t i) const {
    Arrival<Real> a{Real(0), Real(0), Real(0), Real(0), 0};
    rec.get(in, i - first, &a.x, &a.y, &a.cx, &a.cy, &a.id);
#if !defined(__CUDA_ARCH__)
    if (i + kHostPrefetch < slots.count) {
      const std::size_t l = slots(i + kHostPrefetch);
      __builtin_prefetch(x + l, 1);
      __builtin_prefetch(y + l, 1);
      __builtin_prefetch(id + l, 1);
      __builtin_prefetch(dest + l, 1);
    }
#endif
    return a;
  }
  DRIFT_INLINE void operator()(std::size_t i) const {
    const Arrival<Real> a = read(i);
    const std::size_t j = slots(i);
    x[j] = a.x;
    y[j] = a.y;
    if (cx) {
      cx[j] = a.cx;
      cy[j] = a.cy;
    }
    id[j] = a.id;
    dest[j] = rank;
    carry(i, j);
  }
};

}  // namespace detail

/// Where an exchange's arrivals went: arrival i into hole i of the list while there are
/// holes (`fill` of them), then into the slots from `base` on. A slot map for select.hpp
/// (ArriveThenAdvance): the arrivals of an exchange that completed behind the advance of
/// the particles that stayed, written and advanced in one launch.
struct Arrivals {
  std::size_t count = 0, fill = 0, base = 0;
  const std::uint32_t* holes = nullptr;
  DRIFT_INLINE std::size_t operator()(std::size_t i) const { return i < fill ? std::size_t(holes[i]) : base + (i - fill); }
};

}  // namespace drift
