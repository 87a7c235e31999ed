// Copying exchange buffers between the ranks of one node device to device: each rank
// packs its leavers into a device buffer it exports (CUDA IPC), and each receiver copies
// its run straight out of the sender's buffer. MPI then carries only the counts and the
// handles. This is what a CUDA-aware MPI does inside a node; with an MPI that is not
// CUDA-aware it replaces two host staging copies and a host-memory message per pair.
//
// Synchronisation comes from the exchange itself, which is collective (an MPI_Alltoall
// of counts every time). A sender packs exchange k into buffer k % 2; receivers finish
// copying exchange k before they enter the Alltoall of exchange k + 1, and the sender
// can leave that Alltoall only once every rank has entered it, so when it packs
// exchange k + 2 into the same buffer nobody reads it any more. A buffer too small is
// replaced, and the old one is freed two exchanges later for the same reason: peers
// unmap a buffer when they learn of its replacement, in the exchange that replaced it
// (freeing memory another process still maps is undefined behaviour in CUDA).
//
// Replacing a buffer costs every peer that mapped it: unmapping the old one and mapping
// the new one take milliseconds a GB. A one-off exchange (a balance's, the initial one, a
// restart's) that does not fit its buffer therefore replaces none that is large enough
// to serve as a window: its sends are packed into a staging buffer of this rank's own,
// and after the counts they go through the larger of the rank's two send buffers in
// rounds (rounds()): the sender copies the next window of its sends in, the receivers
// copy their parts out, with a node barrier between the two. After the counts of
// exchange k neither buffer is read any more, so either may be the window; the last
// round ends with a barrier after the receivers' copies, so that the next exchange may
// pack into it again. A caller that has not packed yet (begin()'s `gather`) writes each
// window itself in its round instead: no staging buffer, and the counts go out before the
// packing.
//
// The handles travel only in exchanges where some rank replaced a buffer (the exchange
// tells every rank whether any did, changed()); otherwise each rank's sends are in the
// buffer it last published for that slot. The copies are queued on the stream the
// unpack runs on and waited for at the start of the next exchange (finish()), before its
// Alltoall, which keeps the rule above.
#pragma once

#include <mpi.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <exception>
#include <memory>
#include <type_traits>
#include <utility>
#include <vector>

#include "drift/detail/buffer_policy.hpp"
#include "drift/error.hpp"
#include "drift/detail/particles.hpp"
#include "drift/timers.hpp"

namespace drift {

namespace detail {
/// A backend whose memory other processes cannot map: every export fails.
struct NoPeerMemory {
  using Handle = unsigned char;
  using Mapping = unsigned char;
  static bool export_handle(const void*, Handle*) { return false; }
  static bool open(const Handle&, Mapping*) { return false; }
  static void close(const Mapping&) {}
  static void copy_async(void*, const Mapping&, std::size_t, std::size_t) {}
  static const void* view(const Mapping&, std::size_t, std::size_t, std::vector<unsigned char>&) { return nullptr; }
  static void wait() {}
};
template <class B, class = void>
struct PeerMemoryOf {
  using type = NoPeerMemory;
  static constexpr bool available = false;
};
template <class B>
struct PeerMemoryOf<B, std::void_t<typename B::PeerMemory>> {
  using type = typename B::PeerMemory;
  static constexpr bool available = true;
};
}  // namespace detail

/// Whether a backend can map other processes' memory (CudaBackend::PeerMemory). A
/// PeerMemory has a Handle (trivially copyable, sent through MPI) and a Mapping, and
///   bool export_handle(const void* base, Handle*)   // base: the start of an allocation
///   bool open(const Handle&, Mapping*)
///   void close(const Mapping&)
///   void copy_async(void* dst, const Mapping&, std::size_t offset_bytes, std::size_t bytes)
///   const void* view(const Mapping&, std::size_t offset_bytes, std::size_t bytes,
///                    std::vector<unsigned char>& scratch)  // the bytes where kernels read them
///   void wait()                                      // completes the queued copies
template <class Backend>
inline constexpr bool has_peer_memory = detail::PeerMemoryOf<Backend>::available;

/// The exported send buffers of one rank and its mappings of its node peers' buffers.
/// Every member function taking part in an exchange must be called by every rank of
/// `comm`, once per exchange, in the same order.
template <class T, class Backend>
class NodePeers {
  using PM = typename detail::PeerMemoryOf<Backend>::type;
  using Handle = typename PM::Handle;
  using Map = typename PM::Mapping;
  template <class U>
  using vec = typename Backend::template vector<U>;
  template <class U>
  using buf = typename Backend::template buffer<U>;  ///< written before read: no fill

 public:
  /// Collective over `comm`. Maps one buffer of every other rank of this node as a probe;
  /// node copies are on only when every rank of the node could map all of them. With
  /// `required`, a failure throws drift::Error (exit code 2) on every rank of the node.
  /// `window`: the fewest elements a send buffer must hold to carry a larger one-off
  /// exchange in rounds (begin()).
  NodePeers(MPI_Comm comm, bool required, std::size_t window) : window_(std::max<std::size_t>(window, 1)) {
    int size = 0;
    MPI_Comm_size(comm, &size);
    MPI_Comm_split_type(comm, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &node_);
    MPI_Comm_rank(node_, &me_);
    MPI_Comm_size(node_, &peers_);
    node_rank_.assign(std::size_t(size), MPI_UNDEFINED);
    {
      MPI_Group world, node;
      MPI_Comm_group(comm, &world);
      MPI_Comm_group(node_, &node);
      std::vector<int> ranks(static_cast<std::size_t>(size));
      for (int r = 0; r < size; ++r) ranks[std::size_t(r)] = r;
      MPI_Group_translate_ranks(world, size, ranks.data(), node, node_rank_.data());
      MPI_Group_free(&world);
      MPI_Group_free(&node);
    }
    all_local_ = peers_ == size;
    cache_.assign(std::size_t(peers_), std::vector<Mapping>(2));
    published_.assign(std::size_t(peers_), std::vector<Record>(2));
    if (peers_ == 1) return;  // nobody to copy from

    vec<T> probe(1);
    Record mine{};
    mine.valid = PM::export_handle(raw(probe), &mine.handle) ? 1 : 0;
    std::vector<Record> theirs(static_cast<std::size_t>(peers_));
    MPI_Allgather(&mine, int(sizeof(Record)), MPI_BYTE, theirs.data(), int(sizeof(Record)), MPI_BYTE, node_);
    int ok = mine.valid;
    for (int p = 0; p < peers_; ++p) {
      if (p == me_) continue;
      if (!theirs[std::size_t(p)].valid) {
        ok = 0;
        continue;
      }
      Map m{};
      if (PM::open(theirs[std::size_t(p)].handle, &m))
        PM::close(m);
      else
        ok = 0;
    }
    // Every rank unmapped the probes before it enters, so they may be freed after.
    int all = 0;
    MPI_Allreduce(&ok, &all, 1, MPI_INT, MPI_MIN, node_);
    enabled_ = all == 1;
    if (!enabled_ && required) {
      MPI_Comm_free(&node_);  // no destructor runs for a constructor that throws
      throw Error(
          "migration.node_copy = \"on\": the ranks of this node cannot map each other's device memory "
          "(CUDA IPC); use \"auto\" or \"off\" to exchange through MPI",
          2);
    }
  }

  ~NodePeers() {
    if (pending_ && std::uncaught_exceptions() == 0) PM::wait();
    for (auto& peer : cache_)
      for (auto& m : peer)
        if (m.open) PM::close(m.map);
    if (std::uncaught_exceptions() == 0) {
      // Peers may free their buffers only once nobody maps them.
      MPI_Barrier(node_);
    } else {
      // The run is failing and the peers may never arrive: keep the buffers mapped
      // elsewhere alive until the process exits rather than free them under a peer.
      for (auto& s : slot_) (void)new buf<T>(std::move(s));
      for (auto& r : retired_) (void)new buf<T>(std::move(r.buffer));
    }
    MPI_Comm_free(&node_);
  }
  NodePeers(const NodePeers&) = delete;
  NodePeers& operator=(const NodePeers&) = delete;

  bool enabled() const { return enabled_; }
  /// Whether `rank` (of the communicator given to the constructor) is another rank of
  /// this node served by device copies.
  bool local(int rank) const {
    const int p = node_rank_[std::size_t(rank)];
    return enabled_ && p != MPI_UNDEFINED && p != me_;
  }

  /// Whether every rank of the communicator is on this node (then nothing goes through MPI).
  bool all_local() const { return enabled_ && all_local_; }
  /// Whether `rank` (of the communicator given to the constructor) is a rank of this node,
  /// this one included.
  bool same_node(int rank) const { return node_rank_[std::size_t(rank)] != MPI_UNDEFINED; }

  /// Starts an exchange of `n` elements: where to pack them (null when n is 0 and no
  /// buffer was ever needed). A step's exchange packs into this exchange's send buffer,
  /// which is replaced when too small or oversized (buffer_policy.hpp) by one of n and a
  /// half elements, so that the next exchanges' sizes fit it too. A one-off exchange
  /// (`exact`) that does not fit that buffer is packed into the staging buffer and sent
  /// in rounds through the larger of the two send buffers (see the top of this file);
  /// only when both hold fewer than min(n, window) elements is this exchange's buffer
  /// replaced, by one of that many (no rounds when that is n). A one-off exchange gives
  /// no buffer back.
  ///
  /// `align`: the elements of one record (the same on every rank); windows hold whole
  /// records. `gather`: a one-off exchange whose sends are not packed yet (null is
  /// returned): they always go in rounds, written into each window by the caller's
  /// gather (rounds()), with no staging buffer.
  T* begin(std::size_t n, bool exact = false, std::size_t align = 1, bool gather = false) {
    ++exchange_;
    align_ = std::max<std::size_t>(align, 1);
    gather_ = gather && exact && n > 0;
    // Buffers replaced two exchanges ago are mapped by nobody now.
    while (!retired_.empty() && retired_.front().at + 2 <= exchange_) {
      TraceSpan t("node copies: free a replaced send buffer");
      retired_.erase(retired_.begin());
    }
    const int s = int(exchange_ % 2);
    n_ = n;
    use_ = s;
    staged_ = false;
    if (gather_ || (exact && n > slot_[s].size())) {
      const int larger = slot_[1 - s].size() > slot_[s].size() ? 1 - s : s;
      if (windowed(slot_[larger].size()) < std::min(n, windowed(window_)))
        replace(s, std::max(std::min(n, windowed(window_)), align_));
      else
        use_ = larger;
      if (gather_) {
        staged_ = true;  // in rounds, each window gathered by the caller
        return nullptr;
      }
      if (use_ != s || n > slot_[use_].size()) {
        staged_ = true;
        if (stage_.size() < n) {
          TraceSpan t("node copies: a new staging buffer", n * sizeof(T));
          fit_scratch(stage_, n);
        }
        return raw(stage_);
      }
    } else if (n > slot_[s].size() || (!exact && buffer_oversized(slot_[s].size(), n))) {
      replace(s, std::max<std::size_t>(n + n / 2, 1));
    }
    if (!exact && buffer_oversized(stage_.size(), n)) buf<T>().swap(stage_);  // the steps stage nothing
    return slot_[s].size() ? raw(slot_[s]) : nullptr;
  }

  /// What the counts tell every rank of this exchange's sends (the same to each): 0 when
  /// they are in this exchange's send buffer, else (rounds << 1 | the window's slot).
  int window_info() const {
    if (!staged_) return 0;
    const std::size_t w = windowed(slot_[use_].size());
    return int(((n_ + w - 1) / w) << 1) | use_;
  }
  /// The rounds an exchange whose ranks told `info` (window_info()) takes.
  static int rounds_of(int info) { return info >> 1; }

  /// Waits for the copies of the last exchange: every rank calls it before the counts of
  /// the next (see the top of this file).
  void finish() {
    if (!pending_) return;
    TraceSpan t("node copies: wait for the last exchange's");
    PM::wait();
    pending_ = false;
  }

  /// Whether this exchange's send buffer is not the one last published for its slot
  /// (begin() replaced it): then some rank must call publish(true).
  bool changed() const {
    const int s = int(exchange_ % 2);
    return generation_[s] != mine_[s];
  }

  /// Collective over the node, with the same `any` on every rank (whether changed() holds
  /// on any rank): tells the peers which buffer this exchange's sends are in and unmaps
  /// the peers' buffers that were replaced. Without `any` nothing travels. Returns `any`.
  bool publish(bool any) {
    const int s = int(exchange_ % 2);
    if (!any) return false;
    TraceSpan t("node copies: publish the buffers");
    Record mine{};
    mine.handle = handle_[s];
    mine.generation = generation_[s];
    mine.valid = generation_[s] != 0;
    mine.bytes = slot_[s].size() * sizeof(T);
    mine_[s] = generation_[s];
    std::vector<Record> all(static_cast<std::size_t>(peers_));
    MPI_Allgather(&mine, int(sizeof(Record)), MPI_BYTE, all.data(), int(sizeof(Record)), MPI_BYTE, node_);
    for (int p = 0; p < peers_; ++p) {
      const Record& r = all[std::size_t(p)];
      published_[std::size_t(p)][std::size_t(s)] = r;
      Mapping& m = cache_[std::size_t(p)][std::size_t(s)];
      if (p != me_ && r.valid && m.generation != r.generation && m.open) {
        PM::close(m.map);
        m = Mapping{};
      }
    }
    return true;
  }

  /// Queues a copy of `count` elements at `offset` of `rank`'s sends to dst + at (device
  /// memory), on the stream the unpack runs on; finish() completes it. `info` is what that
  /// rank's window_info() told: sends in rounds are copied by rounds(), which keeps `dst`
  /// and `at` apart: with its `direct_from`, a run's elements from there on are never
  /// copied into dst.
  void copy_from(int rank, std::size_t offset, std::size_t count, T* dst, std::size_t at, int info) {
    const int p = node_rank_[std::size_t(rank)];
    if (info) {
      const int w = info & 1;
      const Map& m = mapped(p, w);  // mapped now: nothing of the rounds waits for it
      windowed_.push_back({&m, windowed(std::size_t(published_[std::size_t(p)][std::size_t(w)].bytes / sizeof(T))),
                           offset, count, dst, at});
      return;
    }
    PM::copy_async(dst + at, mapped(p, int(exchange_ % 2)), offset * sizeof(T), count * sizeof(T));
    pending_ = true;
  }

  /// Collective over the node, after copy_from() of every run, with the same `total` on
  /// every rank (the most rounds any rank's window_info() asked for): the sends of the
  /// ranks that staged them, window by window (see the top of this file). With begin()'s
  /// `gather`, `gather(window, first, count)` writes elements [first, first + count) of
  /// this rank's sends (whole records) into the window and returns once they are there;
  /// otherwise they are copied from the staging buffer. The parts of the runs copy_from()
  /// queued for dst + at with at at `direct_from` or beyond are not copied:
  /// `unpack(src, at, count)` takes each straight from the window (src: where kernels
  /// read it) and returns once it is done with it. Returns when every rank is done with
  /// its parts of every window: nothing is left pending.
  template <class Gather, class Unpack>
  void rounds(int total, Gather&& gather, std::size_t direct_from, Unpack&& unpack) {
    if (total <= 0) return;
    TraceSpan t("node copies: rounds through the windows", n_ * sizeof(T));
    const std::size_t own = staged_ ? windowed(slot_[use_].size()) : 0;
    for (int r = 0; r < total; ++r) {
      const std::size_t at = std::size_t(r) * own;
      if (r > 0) {
        PM::wait();
        MPI_Barrier(node_);  // nobody reads the last round's windows any more
      }
      if (staged_ && at < n_) {
        if (gather_) {
          TraceSpan g("node copies: gather a window", std::min(own, n_ - at) * sizeof(T));
          gather(raw(slot_[use_]), at, std::min(own, n_ - at));
        } else {
          Backend::copy_beside(raw(slot_[use_]), raw(stage_) + at, std::min(own, n_ - at) * sizeof(T));
          Backend::wait_beside();
        }
      }
      MPI_Barrier(node_);  // this round's windows are filled
      for (const Windowed& c : windowed_) {
        const std::size_t lo = std::max(c.offset, std::size_t(r) * c.window);
        const std::size_t hi = std::min(c.offset + c.count, std::size_t(r + 1) * c.window);
        if (lo >= hi) continue;
        const std::size_t at = c.at + (lo - c.offset), from = (lo - std::size_t(r) * c.window) * sizeof(T);
        const std::size_t copied = at >= direct_from ? 0 : std::min(hi - lo, direct_from - at);
        if (copied) PM::copy_async(c.dst + at, *c.map, from, copied * sizeof(T));
        if (copied < hi - lo) {
          const std::size_t n = hi - lo - copied, bytes = n * sizeof(T);
          unpack(static_cast<const T*>(PM::view(*c.map, from + copied * sizeof(T), bytes, view_)), at + copied, n);
        }
      }
    }
    PM::wait();
    MPI_Barrier(node_);  // the windows may be packed into again
    windowed_.clear();
    pending_ = false;
  }

  /// Device memory held in send buffers, the retired ones included.
  std::size_t buffer_bytes() const {
    std::size_t n = slot_[0].capacity() + slot_[1].capacity() + stage_.capacity();
    for (const auto& r : retired_) n += r.buffer.capacity();
    return n * sizeof(T);
  }

 private:
  struct Record {
    Handle handle;
    std::uint64_t generation;
    std::uint64_t bytes;  ///< the buffer's size (a window's, in rounds)
    int valid;
  };
  /// A run to copy in rounds: `count` elements at `offset` of a peer's sends, through its
  /// window of `window` elements, to dst + at.
  struct Windowed {
    const Map* map;
    std::size_t window, offset, count;
    T* dst;
    std::size_t at;
  };

  /// The elements of a window of a buffer of `n`: whole records.
  std::size_t windowed(std::size_t n) const { return n / align_ * align_; }

  /// Replaces this rank's send buffer in `slot` by a new one of `room` elements, exported.
  void replace(int slot, std::size_t room) {
    TraceSpan t("node copies: a new send buffer", room * sizeof(T));
    auto& b = slot_[slot];
    if (b.size()) retired_.push_back({std::move(b), exchange_});
    b = buf<T>(room);
    if (!PM::export_handle(raw(b), &handle_[slot]))
      throw Error("node copies: cannot export the exchange buffer to the node's other ranks", 3);
    generation_[slot] = ++generations_;
  }

  /// Node rank p's buffer of `slot` as last published, mapped into this process (mapped
  /// now if it was not).
  const Map& mapped(int p, int slot) {
    const Record& r = published_[std::size_t(p)][std::size_t(slot)];
    if (!r.valid) throw Error("node copies: a node peer sent particles without a published buffer", 3);
    Mapping& m = cache_[std::size_t(p)][std::size_t(slot)];
    if (m.open && m.generation != r.generation) {
      PM::close(m.map);
      m = Mapping{};
    }
    if (!m.open) {
      TraceSpan t("node copies: map a peer's buffer", std::size_t(r.bytes));
      if (!PM::open(r.handle, &m.map)) throw Error("node copies: cannot map a node peer's exchange buffer", 3);
      m.open = true;
      m.generation = r.generation;
    }
    return m.map;
  }
  struct Mapping {
    Map map{};
    bool open = false;
    std::uint64_t generation = 0;
  };
  struct Retired {
    buf<T> buffer;
    std::uint64_t at;
  };

  MPI_Comm node_ = MPI_COMM_NULL;
  int me_ = 0, peers_ = 1;
  bool enabled_ = false;
  bool all_local_ = false;  ///< the communicator is this node
  std::vector<int> node_rank_;  ///< rank of comm -> rank of the node, or MPI_UNDEFINED
  std::uint64_t exchange_ = 0, generations_ = 0;
  std::size_t window_;  ///< the fewest elements a window holds (begin())
  buf<T> slot_[2];
  buf<T> stage_;  ///< a one-off exchange's sends, when they go in rounds (not exported)
  int use_ = 0;  ///< the slot this exchange's sends go through
  bool staged_ = false;  ///< this exchange's sends go in rounds (from stage_, or gathered: gather_)
  bool gather_ = false;  ///< the caller gathers this exchange's sends into each window (rounds())
  std::size_t align_ = 1;  ///< the elements of one record in this exchange
  std::size_t n_ = 0;  ///< this exchange's elements
  std::vector<Windowed> windowed_;  ///< this exchange's runs to copy in rounds
  std::vector<unsigned char> view_;  ///< PM::view()'s room, where the peers' memory is not addressable
  Handle handle_[2]{};
  std::uint64_t generation_[2] = {0, 0};
  std::vector<Retired> retired_;
  std::vector<std::vector<Record>> published_;  ///< the buffers last published, [node rank][slot]
  std::uint64_t mine_[2] = {0, 0};             ///< the generations this rank last published, by slot
  std::vector<std::vector<Mapping>> cache_;    ///< [node rank][slot]
  bool pending_ = false;                       ///< copies queued and not yet waited for
};

}  // namespace drift
