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
// The handles travel only in exchanges where some rank replaced a buffer (the exchange
// tells every rank whether any did, changed()); otherwise each rank's sends are in the
// buffer it last published for that slot. The copies are queued on the stream the
// unpack runs on and waited for at the start of the next exchange (finish()), before its
// Alltoall, which keeps the rule above.
#pragma once

#include <mpi.h>

#include <cstdint>
#include <cstring>
#include <exception>
#include <memory>
#include <type_traits>
#include <utility>
#include <vector>

#include "drift/buffer_policy.hpp"
#include "drift/error.hpp"
#include "drift/particles.hpp"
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

 public:
  /// Collective over `comm`. Maps one buffer of every other rank of this node as a probe;
  /// node copies are on only when every rank of the node could map all of them. With
  /// `required`, a failure throws drift::Error (exit code 2) on every rank of the node.
  NodePeers(MPI_Comm comm, bool required) {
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
      for (auto& s : slot_) (void)new vec<T>(std::move(s));
      for (auto& r : retired_) (void)new vec<T>(std::move(r.buffer));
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

  /// Starts an exchange: room for `n` elements in this exchange's send buffer (null when
  /// n is 0 and the buffer was never needed). A buffer too small or oversized
  /// (buffer_policy.hpp) is replaced: by one of n and a half elements, so that the next
  /// exchanges' sizes fit it too, or of n exactly with `exact` (a one-off exchange).
  T* begin(std::size_t n, bool exact = false) {
    ++exchange_;
    // Buffers replaced two exchanges ago are mapped by nobody now.
    while (!retired_.empty() && retired_.front().at + 2 <= exchange_) {
      TraceSpan t("node copies: free a replaced send buffer");
      retired_.erase(retired_.begin());
    }
    const int s = int(exchange_ % 2);
    auto& buf = slot_[s];
    if (n > buf.size() || buffer_oversized(buf.size(), n)) {
      const std::size_t room = std::max<std::size_t>(exact ? n : n + n / 2, 1);
      TraceSpan t("node copies: a new send buffer", room * sizeof(T));
      if (buf.size()) retired_.push_back({std::move(buf), exchange_});
      buf = vec<T>(room);
      if (!PM::export_handle(raw(buf), &handle_[s]))
        throw Error("node copies: cannot export the exchange buffer to the node's other ranks", 3);
      generation_[s] = ++generations_;
    }
    return buf.size() ? raw(buf) : nullptr;
  }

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

  /// Queues a copy of `count` elements at `offset` of `rank`'s published buffer to `dst`
  /// (device memory), on the stream the unpack runs on; finish() completes it.
  void copy_from(int rank, std::size_t offset, std::size_t count, T* dst) {
    const int p = node_rank_[std::size_t(rank)];
    const int s = int(exchange_ % 2);
    const Record& r = published_[std::size_t(p)][std::size_t(s)];
    if (!r.valid) throw Error("node copies: a node peer sent particles without a published buffer", 3);
    Mapping& m = cache_[std::size_t(p)][std::size_t(s)];
    if (!m.open) {
      TraceSpan t("node copies: map a peer's buffer", std::size_t(r.bytes));
      if (!PM::open(r.handle, &m.map))
        throw Error("node copies: cannot map a node peer's exchange buffer", 3);
      m.open = true;
      m.generation = r.generation;
    }
    PM::copy_async(dst, m.map, offset * sizeof(T), count * sizeof(T));
    pending_ = true;
  }

  /// Device memory held in send buffers, the retired ones included.
  std::size_t buffer_bytes() const {
    std::size_t n = slot_[0].capacity() + slot_[1].capacity();
    for (const auto& r : retired_) n += r.buffer.capacity();
    return n * sizeof(T);
  }

 private:
  struct Record {
    Handle handle;
    std::uint64_t generation;
    std::uint64_t bytes;  ///< the buffer's size (for the trace)
    int valid;
  };
  struct Mapping {
    Map map{};
    bool open = false;
    std::uint64_t generation = 0;
  };
  struct Retired {
    vec<T> buffer;
    std::uint64_t at;
  };

  MPI_Comm node_ = MPI_COMM_NULL;
  int me_ = 0, peers_ = 1;
  bool enabled_ = false;
  std::vector<int> node_rank_;  ///< rank of comm -> rank of the node, or MPI_UNDEFINED
  std::uint64_t exchange_ = 0, generations_ = 0;
  vec<T> slot_[2];
  Handle handle_[2]{};
  std::uint64_t generation_[2] = {0, 0};
  std::vector<Retired> retired_;
  std::vector<std::vector<Record>> published_;  ///< the buffers last published, [node rank][slot]
  std::uint64_t mine_[2] = {0, 0};             ///< the generations this rank last published, by slot
  std::vector<std::vector<Mapping>> cache_;    ///< [node rank][slot]
  bool pending_ = false;                       ///< copies queued and not yet waited for
};

}  // namespace drift
