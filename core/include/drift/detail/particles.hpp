// Structure-of-arrays particle storage on one backend, with the hole
// bookkeeping of the paper's memory scheme (§2): a slot whose particle left
// keeps its place and is marked `kHole` in `dest` until it is removed.
#pragma once

#include <algorithm>
#include <climits>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include <thrust/copy.h>
#include <thrust/for_each.h>
#include <thrust/gather.h>
#include <thrust/iterator/counting_iterator.h>
#include <thrust/iterator/zip_iterator.h>
#include <thrust/memory.h>
#include <thrust/remove.h>
#include <thrust/tuple.h>

#include "drift/attributes.hpp"
#include "drift/domain.hpp"
#include "drift/error.hpp"
#include "drift/macros.hpp"

namespace drift {

/// The raw (device or host) pointer behind a backend vector, for kernels.
template <class V>
auto raw(V& v) {
  return thrust::raw_pointer_cast(v.data());
}

/// Destination flag of an empty slot: larger than any rank (paper §2).
constexpr int kHole = INT_MAX;

/// The most columns a store carries beside the particle's own arrays (attributes.hpp).
inline constexpr int kMaxCarried = kMaxCarriedColumns;

/// A store's carried columns for a kernel: column a of slot i is col[a][i], a word that
/// travels with the particle bit for bit.
struct CarriedColumns {
  std::uint64_t* col[kMaxCarried] = {};
  int n = 0;
};

/// One particle as it travels between ranks, in whole 8-byte words: x and y, then cx and
/// cy (its position's compensation) only when the run compensates, then the id, then its
/// carried columns' words. Float32 positions share words: without carried columns a record
/// is 3 or 5 words in float64, 2 or 3 in float32.
template <class Real>
struct PackedRecord {
  using Word = std::uint64_t;
  bool compensated = false;
  int carried = 0;  ///< carried columns

  DRIFT_INLINE int reals() const { return compensated ? 4 : 2; }
  /// Words per particle.
  DRIFT_INLINE int words() const { return int((reals() * sizeof(Real) + 7) / 8) + 1 + carried; }
  std::size_t bytes() const { return std::size_t(words()) * sizeof(Word); }

  /// Writes particle k of a buffer of records. Word by word, as the reals' bytes lie in
  /// memory (float32 pairs share a word, the first in its low half): a copy of a
  /// run-time length would become a byte loop through local memory on the device.
  DRIFT_INLINE void put(Word* buf, std::size_t k, Real x, Real y, Real cx, Real cy, std::uint64_t id) const {
    Word* r = buf + k * std::size_t(words());
    if constexpr (sizeof(Real) == sizeof(Word)) {
      r[0] = bits(x);
      r[1] = bits(y);
      if (compensated) {
        r[2] = bits(cx);
        r[3] = bits(cy);
      }
    } else {
      r[0] = pair(x, y);
      if (compensated) r[1] = pair(cx, cy);
    }
    r[words() - 1 - carried] = id;
  }
  /// Writes slot i's carried words into record k.
  DRIFT_INLINE void put_carried(Word* buf, std::size_t k, const CarriedColumns& c, std::size_t i) const {
    Word* r = buf + k * std::size_t(words()) + std::size_t(words() - carried);
    for (int a = 0; a < carried; ++a) r[a] = c.col[a][i];
  }
  /// Writes record k's carried words into slot j.
  DRIFT_INLINE void get_carried(const Word* buf, std::size_t k, const CarriedColumns& c, std::size_t j) const {
    const Word* r = buf + k * std::size_t(words()) + std::size_t(words() - carried);
    for (int a = 0; a < carried; ++a) c.col[a][j] = r[a];
  }
  /// Reads particle k (cx, cy untouched unless compensated).
  DRIFT_INLINE void get(const Word* buf, std::size_t k, Real* x, Real* y, Real* cx, Real* cy,
                        std::uint64_t* id) const {
    const Word* r = buf + k * std::size_t(words());
    if constexpr (sizeof(Real) == sizeof(Word)) {
      *x = real(r[0]);
      *y = real(r[1]);
      if (compensated) {
        *cx = real(r[2]);
        *cy = real(r[3]);
      }
    } else {
      unpair(r[0], x, y);
      if (compensated) unpair(r[1], cx, cy);
    }
    *id = r[words() - 1 - carried];
  }

 private:
  static_assert(sizeof(Real) == sizeof(Word) || 2 * sizeof(Real) == sizeof(Word), "float32 or float64 reals");
  using Half = std::uint32_t;
  DRIFT_INLINE static Word bits(Real v) {
    Word w;
    std::memcpy(&w, &v, sizeof(Word));
    return w;
  }
  DRIFT_INLINE static Real real(Word w) {
    Real v;
    std::memcpy(&v, &w, sizeof(Real));
    return v;
  }
  DRIFT_INLINE static Word pair(Real a, Real b) {
    Half ha, hb;
    std::memcpy(&ha, &a, sizeof(Half));
    std::memcpy(&hb, &b, sizeof(Half));
    return Word(ha) | (Word(hb) << 32);
  }
  DRIFT_INLINE static void unpair(Word w, Real* a, Real* b) {
    const Half ha = Half(w), hb = Half(w >> 32);
    std::memcpy(a, &ha, sizeof(Real));
    std::memcpy(b, &hb, sizeof(Real));
  }
};

/// Cells a side of the grid over a rank's subdomain that ParticleStore::sort_by_cell
/// orders by: 2^20 cells, keys of 21 bits with the holes' key.
inline constexpr int kOrderCells = 1024;

/// Slot i's place in the cell order (sort_by_cell): its cell, numbered column by column
/// (x-major, each column from the bottom), or past every cell for a hole; and i.
template <class Real>
struct CellKey {
  const Real *x, *y;
  const int* dest;
  std::uint32_t *key, *slot;
  double x0, y0, per_x, per_y;  ///< the grid's corner and cells per unit length
  int cells;                    ///< a side
  DRIFT_INLINE static int clamp(double c, int n) { return c < 0 ? 0 : c >= double(n) ? n - 1 : int(c); }
  DRIFT_INLINE void operator()(std::size_t i) const {
    slot[i] = std::uint32_t(i);
    if (dest[i] == kHole) {
      key[i] = std::uint32_t(cells) * std::uint32_t(cells);
      return;
    }
    const int ix = clamp((double(x[i]) - x0) * per_x, cells), iy = clamp((double(y[i]) - y0) * per_y, cells);
    key[i] = std::uint32_t(ix) * std::uint32_t(cells) + std::uint32_t(iy);
  }
};

template <class Real, class Backend>
struct ParticleStore {
  /// Arrays whose new elements are not filled when they grow (NoInit): every slot added
  /// is written by whoever adds it (resize()).
  template <class T>
  using vec = typename Backend::template buffer<T>;

  vec<Real> x, y;
  vec<std::uint64_t> id;
  vec<int> dest;  ///< owner rank after the last advance; kHole for an empty slot
  /// With compensation on: the rounding error of each position, carried along so that
  /// x + cx is the position to about twice the working precision (Kahan summation of
  /// the steps). Empty otherwise.
  vec<Real> cx, cy;
  bool compensated = false;
  /// Carried columns (CarriedLayout): one word a slot each, moved with the particle.
  std::vector<vec<std::uint64_t>> columns;
  std::int64_t holes = 0;

  /// The carried columns' arrays now (they move when the store grows or is re-sorted).
  CarriedColumns carried() {
    CarriedColumns c;
    c.n = int(columns.size());
    for (int a = 0; a < c.n; ++a) c.col[a] = raw(columns[std::size_t(a)]);
    return c;
  }

  /// Slots in use: [0, slots()) of every array. The arrays are the store's capacity, so
  /// that appending arrivals writes them once instead of first filling them with zeros.
  std::size_t slots() const { return used_; }
  std::size_t bytes_per_slot() const {
    return (compensated ? 4 : 2) * sizeof(Real) + (1 + columns.size()) * sizeof(std::uint64_t) + sizeof(int);
  }
  std::int64_t live() const { return std::int64_t(slots()) - holes; }

  /// Sets the slot count, keeping the first min(old, n) slots. Slots beyond the old
  /// count hold whatever they held (anything, in a store that grew), so whoever adds
  /// slots writes them. The arrays grow by half again, or to n where that does not fit the
  /// device; a failed allocation becomes a drift::Error naming the rank and the sizes
  /// instead of an abort.
  void resize(std::size_t n, int rank) {
    const std::size_t have = capacity();
    std::size_t room = have;
    if (n > have) {  // asking the device costs a driver call: only when growing
      room = std::max(n, have + have / 2);
      const std::size_t free = Backend::free_memory();
      if (free != 0 && (n - have) * bytes_per_slot() > free)
        fail(n, rank, "only " + std::to_string(free) + " bytes free");
      if (free != 0 && (room - have) * bytes_per_slot() > free) room = n;
    }
    try {
      grow_to(room);
    } catch (const std::exception& e) {
      fail(n, rank, e.what());
    }
    used_ = n;
  }

  /// Slots every array has room for (x.size() where none failed to grow).
  std::size_t capacity() const {
    std::size_t c = std::min({x.size(), y.size(), id.size(), dest.size()});
    for (const auto& col : columns) c = std::min(c, col.size());
    return compensated ? std::min({c, cx.size(), cy.size()}) : c;
  }

  /// Room for at least `room` slots from now on, where the backend reports that much free
  /// memory (a hint: nothing happens otherwise, and resize() grows the store as usual);
  /// the slots in use are kept. Returns whether the store has that room.
  bool reserve(std::size_t room) {
    const std::size_t have = capacity();
    if (room <= have) return true;
    const std::size_t free = Backend::free_memory();
    if (free != 0 && (room - have) * bytes_per_slot() > free) return false;
    try {
      grow_to(room);
    } catch (const std::exception&) {
      return false;  // the arrays that grew keep their room; capacity() is the least of them
    }
    return true;
  }

  /// Removes every hole, keeping the order of the live particles (a stable partition).
  void remove_holes() {
    if (holes == 0) return;
    if (!columns.empty()) return remove_holes_by_gather();
    std::size_t n = 0;
    if (compensated) {
      auto first = thrust::make_zip_iterator(
          thrust::make_tuple(x.begin(), y.begin(), id.begin(), dest.begin(), cx.begin(), cy.begin()));
      n = std::size_t(thrust::remove_if(Backend::policy(), first, first + slots(), IsHole{}) - first);
    } else {
      auto first =
          thrust::make_zip_iterator(thrust::make_tuple(x.begin(), y.begin(), id.begin(), dest.begin()));
      n = std::size_t(thrust::remove_if(Backend::policy(), first, first + slots(), IsHole{}) - first);
    }
    used_ = n;
    holes = 0;
  }

  /// Removes every hole and orders the live particles by their cell of a kOrderCells x
  /// kOrderCells grid over `box` (CellKey; stable within a cell; points outside go to the
  /// nearest cell): particles near each other, and those near an edge of the box, which
  /// are the ones that leave, then lie in runs of slots, so that their gather and the
  /// arrivals written into their slots move whole sectors. Scratch: 16 bytes a slot for
  /// the sort and one array of the store at a time. Where the backend reports less free
  /// memory than that, it only removes the holes and returns false.
  bool sort_by_cell(const Box& box) {
    const std::size_t n = slots();
    if (n == 0) return true;
    const std::size_t need = n * 4 * sizeof(std::uint32_t) + x.size() * sizeof(std::uint64_t);
    const std::size_t free = Backend::free_memory();
    if (free != 0 && need > free) {
      remove_holes();
      return false;
    }
    using Index = typename Backend::template buffer<std::uint32_t>;
    Index key(n), key_alt(n), slot(n), slot_alt(n);
    const int cells = kOrderCells;
    thrust::for_each(Backend::policy(), thrust::counting_iterator<std::size_t>(0),
                     thrust::counting_iterator<std::size_t>(n),
                     CellKey<Real>{raw(x), raw(y), raw(dest), raw(key), raw(slot), box.lo_x, box.lo_y,
                                   cells / (box.hi_x - box.lo_x), cells / (box.hi_y - box.lo_y), cells});
    int bits = 0;
    while ((std::uint64_t(1) << bits) <= std::uint64_t(cells) * std::uint64_t(cells)) ++bits;
    const bool in_alt = Backend::sort_pairs(raw(key), raw(key_alt), raw(slot), raw(slot_alt), n, bits);
    const std::uint32_t* order = in_alt ? raw(slot_alt) : raw(slot);
    const std::size_t live = std::size_t(this->live());
    permute_all(order, live);
    return true;
  }

  struct NotHole {
    DRIFT_INLINE bool operator()(int d) const { return d != kHole; }
  };
  struct IsHole {
    template <class Tuple>
    DRIFT_INLINE bool operator()(const Tuple& t) const {
      return thrust::get<3>(t) == kHole;
    }
  };

 private:
  /// Every array in the order of slots order[0, live): the re-sorted store of `live` slots.
  void permute_all(const std::uint32_t* order, std::size_t live) {
    const auto permute = [&](auto& a) {
      std::decay_t<decltype(a)> t(a.size());
      thrust::gather(Backend::policy(), order, order + live, raw(a), raw(t));
      a.swap(t);
    };
    permute(x);
    permute(y);
    permute(id);
    permute(dest);
    if (compensated) {
      permute(cx);
      permute(cy);
    }
    for (auto& c : columns) permute(c);
    used_ = live;
    holes = 0;
  }
  /// remove_holes() for a store with carried columns, which a zip of its arrays cannot
  /// hold: the live slots' list, then each array gathered in that order.
  void remove_holes_by_gather() {
    const std::size_t live = std::size_t(this->live());
    typename Backend::template buffer<std::uint32_t> order(live);
    thrust::copy_if(Backend::policy(), thrust::counting_iterator<std::uint32_t>(0),
                    thrust::counting_iterator<std::uint32_t>(std::uint32_t(slots())), dest.begin(), order.begin(),
                    NotHole{});
    permute_all(raw(order), live);
  }
  /// Every array (cx and cy with compensation) at least `room` long.
  void grow_to(std::size_t room) {
    const auto each = [&](auto& v) {
      if (v.size() < room) grow(v, room);
    };
    each(x);
    each(y);
    each(id);
    each(dest);
    if (compensated) {
      each(cx);
      each(cy);
    }
    for (auto& c : columns) each(c);
  }
  /// Exactly `room` elements (Thrust's own growth would double the allocation), of which
  /// only the slots in use are copied: the rest of the old capacity holds nothing.
  template <class V>
  void grow(V& v, std::size_t room) const {
    V t(room);
    const std::size_t keep = std::min(used_, v.size());
    if (keep) thrust::copy(Backend::policy(), v.begin(), v.begin() + std::ptrdiff_t(keep), t.begin());
    v.swap(t);
  }
  std::size_t used_ = 0;

  [[noreturn]] void fail(std::size_t n, int rank, const std::string& why) const {
    const std::size_t per = bytes_per_slot();
    throw Error("rank " + std::to_string(rank) + ": cannot hold " + std::to_string(n) + " particle slots (" +
                    std::to_string(n * per) + " bytes; now " + std::to_string(slots()) +
                    " slots) on backend " + Backend::name + ": " + why,
                3);
  }
};

}  // namespace drift
