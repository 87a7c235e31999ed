// Moving particles to their owners (paper §2.1): leavers are found and packed
// on the device into one buffer ordered by destination rank, then sent: to the
// other ranks of the node by device-to-device copies (NodePeers, when on), to
// the rest with MPI, from device memory if MPI takes it and else through pinned
// host buffers. The arrivals are appended to the store. Destinations are global
// ranks from the SliceGrid, so a particle may cross any number of subdomains in
// one step.
#pragma once

#include <mpi.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <memory>
#include <vector>

#include <thrust/copy.h>
#include <thrust/count.h>
#include <thrust/fill.h>
#include <thrust/for_each.h>
#include <thrust/gather.h>
#include <thrust/iterator/counting_iterator.h>
#include <thrust/iterator/permutation_iterator.h>
#include <thrust/sort.h>
#include <thrust/transform.h>

#include "drift/balance.hpp"
#include "drift/detail/buffer_policy.hpp"
#include "drift/engine.hpp"
#include "drift/error.hpp"
#include "drift/detail/exchange_kernels.hpp"
#include "drift/detail/node_peers.hpp"
#include "drift/detail/particles.hpp"
#include "drift/timers.hpp"

namespace drift {

/// Where an exchange's leavers come from: a step's advance, which put their keys in
/// Migrator::leaver_keys() (`collected`) or found more of them than that room held
/// (`overflowed`); or anything else (`other`: the initial exchange, a balance, a restart).
/// The room for the keys follows the steps' exchanges only.
enum class LeaverKeys { other, collected, overflowed };

/// Buffers and the communicator of the exchange, reused from step to step.
template <class Real, class Backend>
class Migrator {
 public:
  template <class T>
  using vec = typename Backend::template vector<T>;
  /// The exchange's own buffers, written before they are read: no fill when they grow.
  template <class T>
  using buf = typename Backend::template buffer<T>;
  using Word = std::uint64_t;
  using Record = PackedRecord<Real>;

  /// `comm` is the engine's own communicator (collective); `gpu_aware` hands device
  /// buffers to MPI; `node_copy` says whether the ranks of one node copy each other's
  /// buffers device to device (NodePeers) instead: `auto` when MPI is not CUDA-aware
  /// and every rank of the node can map its peers' memory, `on` requires it.
  /// `node_window_bytes`: the least room a node-copy send buffer must have to carry a
  /// larger one-off exchange in rounds instead of being replaced (NodePeers::begin()).
  Migrator(MPI_Comm comm, bool gpu_aware, NodeCopy node_copy = NodeCopy::auto_,
           std::size_t node_window_bytes = kNodeWindowBytes)
      : comm_(comm), gpu_aware_(gpu_aware || Backend::memory_is_host) {
    MPI_Comm_rank(comm_, &rank_);
    MPI_Comm_size(comm_, &size_);
    recv_offsets_.assign(size_ + 1, 0);
    send_info_.resize(kInfo * std::size_t(size_));
    recv_info_.resize(kInfo * std::size_t(size_));
    offsets_.resize(size_ + 1);
    offsets_host_ = static_cast<int*>(offsets_pinned_.reserve(sizeof(int) * (size_ + 1)));
    while ((1 << owner_bits_) < size_) ++owner_bits_;
    stats_.gpu_aware = gpu_aware && !Backend::memory_is_host;
    if constexpr (has_peer_memory<Backend>) {
      if (node_copy == NodeCopy::on || (node_copy == NodeCopy::auto_ && !gpu_aware)) {
        node_ = std::make_unique<NodePeers<Word, Backend>>(comm_, node_copy == NodeCopy::on,
                                                           node_window_bytes / sizeof(Word));
        if (!node_->enabled()) node_.reset();
      }
    } else if (node_copy == NodeCopy::on) {
      throw Error("migration.node_copy = \"on\" needs the CUDA backend (device buffers to copy)", 2);
    }
    stats_.node_copy = bool(node_);
  }
  ~Migrator() {
    if (type_ != MPI_DATATYPE_NULL) MPI_Type_free(&type_);
  }
  Migrator(const Migrator&) = delete;
  Migrator& operator=(const Migrator&) = delete;

  /// Room for the advance over a store of `slots` slots to collect the leavers into
  /// (Backend::transform_select): keys (owner << *shift | slot), `*room` of them. It grows
  /// with the leavers seen. The shift is the slots' bits, so that the sort of the keys
  /// passes over as few bits as the store and the ranks need; slots must fit 32 bits (no
  /// room for a larger store: its exchanges scan it).
  std::uint64_t* leaver_keys(std::size_t slots, std::size_t* room, int* shift) {
    key_shift_ = 1;
    while (key_shift_ < 32 && (std::size_t(1) << key_shift_) < slots) ++key_shift_;
    *room = slots > std::size_t(UINT32_MAX) ? 0 : keys_[cur_].size();
    *shift = key_shift_;
    keys_in_order_ = true;
    return raw(keys_[cur_]);
  }
  /// Room for the keys of the advance of `n` arrivals (the second part of the selection
  /// whose first leaver_keys() gave), with the same shift: `*room` of them, n, or 0 when the
  /// store, now of `slots` slots, has outgrown the keys' slot bits (its exchange then scans
  /// the store).
  std::uint64_t* arrival_keys(std::size_t n, std::size_t slots, std::size_t* room) {
    fit_scratch(arrival_keys_, n);
    *room = slots > (std::size_t(1) << key_shift_) ? 0 : n;
    return raw(arrival_keys_);
  }
  /// Puts the `again` keys of arrival_keys() after the first `first` of leaver_keys()
  /// (rarely any: arrivals that leave at once), so the exchange sorts them all, over every
  /// bit (no longer in slot order). Returns false when they do not fit the room: the keys
  /// are then overflowed.
  bool join_arrival_keys(std::size_t first, std::size_t again) {
    if (!again) return true;
    buf<std::uint64_t>& keys = keys_[cur_];
    if (first + again > keys.size()) return false;
    thrust::copy(Backend::policy_nosync(), arrival_keys_.begin(), arrival_keys_.begin() + std::ptrdiff_t(again),
                 keys.begin() + std::ptrdiff_t(first));
    keys_in_order_ = false;
    return true;
  }

  /// Sends every particle whose dest is another rank to that rank and appends the
  /// arrivals. Leavers' slots become holes; with `compact` the holes are removed
  /// before the arrivals are appended (collective). `leavers`, when >= 0, is the
  /// number of leavers already known (counted by the advance), saving a pass; with
  /// LeaverKeys::collected the advance also left their keys in leaver_keys(), so the
  /// exchange sorts those and packs, with no pass over the store at all.
  /// begin() then complete().
  void exchange(ParticleStore<Real, Backend>& s, bool compact, PhaseTimers& timers, std::int64_t leavers = -1,
                LeaverKeys keys = LeaverKeys::other) {
    begin(s, compact, timers, leavers, keys);
    complete(s, timers);
  }

  /// The exchange's first half, on this rank alone: packs the leavers and makes their
  /// slots holes (and removes the holes with `compact`). The owners' counts come to the
  /// host behind the packing, and nothing here waits for them: the caller may queue an
  /// advance of the particles that stay before complete() (which must come before any
  /// other use of the store).
  ///
  /// `defer`: the sort and gather of collected keys are only prepared here (the buffers,
  /// the holes' count, the next advance's key buffer) and launched by launch_pack(), which
  /// the caller calls once it has queued the next advance: the host's part of launching
  /// them then runs beside that advance instead of before it. complete() launches them if
  /// the caller did not. Not with `compact` (its compaction follows the gather at once).
  void begin(ParticleStore<Real, Backend>& s, bool compact, PhaseTimers& timers, std::int64_t leavers = -1,
             LeaverKeys keys = LeaverKeys::other, bool defer = false) {
    refuse_unwritten();
    rec_ = Record{s.compensated, int(s.columns.size())};
    {
      ScopedPhase t(timers, Phase::pack);
      send_ptr_ = pack(s, leavers, keys, &nl_, defer && !compact, !compact);
    }
    compact_ = compact;
    if (compact) {
      ScopedPhase t(timers, Phase::resort);
      Backend::main_after_pack();  // the gather read the leavers' slots first
      s.remove_holes();
    }
  }

  /// The exchange's second half (collective): the counts, the runs by node copies or MPI,
  /// and the arrivals' unpack, queued and not waited for. The arrivals fill the holes this
  /// exchange's leavers left (when the holes stay: with compaction they are gone), so a
  /// store that receives as many as it sends stays dense. Returns where they went.
  /// `behind_advance`: an advance was queued since begin() (counted in the stats).
  /// `by_caller`: the store makes room for the arrivals, and the caller writes them in a
  /// launch of its own (unpacker(), then unpacked()) instead of the unpack's: the advance
  /// of the arrivals writes each one and advances it in one kernel.
  Arrivals complete(ParticleStore<Real, Backend>& s, PhaseTimers& timers, bool behind_advance = false,
                    bool by_caller = false) {
    if (behind_advance) ++stats_.overlapped;
    {
      ScopedPhase t(timers, Phase::pack);
      launch_pack(s);
      TraceSpan w("pack: wait for the owners' counts");
      packed_.wait();
      std::memcpy(offsets_.data(), offsets_host_, sizeof(int) * (size_ + 1));
    }
    {
      ScopedPhase t(timers, Phase::transfer);
      stage_sends(send_ptr_);
    }
    const std::size_t holes = compact_ ? 0 : nl_;
    std::size_t nr = 0;
    {
      ScopedPhase t(timers, Phase::mpi);
      nr = send_and_receive(s, holes, !by_caller);
    }
    if (recv_host_) {
      ScopedPhase t(timers, Phase::transfer);
      for_each_remote_run(recv_offsets_, [&](int a, int b) {
        Backend::copy_beside(raw(recv_) + words(a), recv_host_ + words(a), std::size_t(b - a) * rec_.bytes());
      });
      Backend::after_beside();
    }
    Arrivals a;
    {
      ScopedPhase t(timers, Phase::unpack);
      // The arrivals take the leavers' slots once the gather has read them, and their
      // list.
      Backend::main_after_pack();
      if (!room_made_) room_ = make_room(s, nr, std::min(nr, holes));
      room_made_ = false;
      a = room_;
      // The rounds wrote the arrivals past the holes straight from the peers' windows.
      Arrivals rest = a;
      if (direct_) rest.count = a.fill;
      write_arrivals(s, rest, !by_caller);
      direct_ = false;
    }
    ++stats_.exchanges;
    stats_.sent += std::int64_t(nl_);
    stats_.received += std::int64_t(nr);
    stats_.buffer_bytes = std::int64_t(buffer_bytes());
    stats_.buffer_bytes_peak = std::max(stats_.buffer_bytes_peak, stats_.buffer_bytes);
    return a;
  }

  /// What writes arrival i of `a` (the last complete()'s, in recv_) into its slot of `s`,
  /// for a launch of the caller's own (complete(..., by_caller)); the store's arrays as
  /// they are now, with room for the arrivals.
  detail::UnpackOne<Real, Arrivals> unpacker(ParticleStore<Real, Backend>& s, const Arrivals& a) {
    return {raw(recv_), rec_, raw(s.x), raw(s.y), comp_x(s), comp_y(s), raw(s.id), raw(s.dest), a, rank_, 0,
            s.carried()};
  }
  /// The caller's launch that writes the arrivals (unpacker()) is queued on the default
  /// stream: the next exchange waits for it before it receives into recv_ again.
  void unpacked() {
    unpacked_.record();
    unpack_pending_ = true;
    left_to_caller_ = 0;
  }

  /// Launches the sort and gather that begin() deferred (nothing when none is pending), on
  /// the pack stream: after what the default stream had queued when begin() ran, and
  /// beside what it queued since.
  void launch_pack(ParticleStore<Real, Backend>& s) {
    if (!deferred_.pending) return;
    deferred_.pending = false;
    launch_sorted(s, deferred_);
  }

  /// Says in the stats whether the steps' exchanges complete behind the next advance.
  void set_overlap(bool on) { stats_.overlap = on; }

  const MigrationStats& stats() const { return stats_; }

 private:
  static constexpr int kTag = 7101;
  /// Ints a pair's counts exchange carries: count, offset, changed, and the sender's
  /// NodePeers::window_info().
  static constexpr int kInfo = 4;

  /// Packs the leavers into the send buffer by owner, then slot (writing *nl and the
  /// owners' offsets in offsets_), and makes their slots holes. With `late`, a one-off
  /// exchange whose every run goes by node copies leaves the gather to its rounds
  /// (late_gather_, send_and_receive()): the counts travel first, and the receivers make
  /// room while the senders gather. Not when the store changes before complete()
  /// (compaction).
  Word* pack(ParticleStore<Real, Backend>& s, std::int64_t leavers, LeaverKeys keys, std::size_t* nl_out,
             bool defer, bool late) {
    const auto pol = Backend::policy();
    const std::size_t n = s.slots();
    auto d = s.dest.begin();
    TraceSpan whole("pack");
    const std::size_t nl = leavers >= 0
                               ? std::size_t(leavers)
                               : std::size_t(thrust::count_if(pol, d, d + n, detail::IsLeaver{rank_}));
    Word* send = nullptr;
    if (nl && keys == LeaverKeys::collected && leavers >= 0 && nl <= keys_[cur_].size()) {
      // Sorted keys order the leavers by owner and, within an owner, by slot: the order
      // of the scan below, so both ways give the same runs. Owners take the key's bits
      // from key_shift_ up to the last rank's width. One launch's keys come in slot order
      // within runs of 2^Backend::select_ordered_bits slots (the whole launch on OpenMP, a
      // warp on CUDA), so a stable sort needs none of the slot bits below that; keys
      // joined from a second launch need all of theirs sorted.
      //
      // On the pack stream: the next advance may run beside it. It stores no particle
      // whose owner is another rank (AdvanceKernel::owned_only), so it leaves the leavers'
      // slots alone while they are gathered, and it collects its keys into the other
      // buffer (keys_[cur_ ^ 1]).
      late_gather_ = nullptr;
      buf<std::uint64_t>& collected = keys_[cur_];
      // Room for the keys in full; a room left oversized by a larger exchange goes back
      // (the last sort that used it is done: complete() waited for it).
      if (buffer_oversized(keys_alt_.capacity(), collected.size())) buf<std::uint64_t>().swap(keys_alt_);
      if (keys_alt_.size() < nl) keys_alt_.resize(collected.size());
      send = send_buffer(nl, keys);
      dev_offsets_.resize(size_ + 1);
      fit_scratch(hole_list_, nl);
      holes_ = raw(hole_list_);
      Backend::pack_after_main();  // the keys, the store and the buffers as the default stream left them
      // What the launch needs, taken now: the next advance's leaver_keys() resets them.
      SortedPack p;
      p.keys = raw(collected);
      p.nl = nl;
      p.begin_bit = keys_in_order_ ? std::min(key_shift_, Backend::select_ordered_bits) : 0;
      p.shift = key_shift_;
      p.send = send;
      if (defer) {
        p.pending = true;
        deferred_ = p;
      } else {
        launch_sorted(s, p);
      }
      sorting_ = true;
    } else if (nl) {
      TraceSpan t("pack: scan, sort and gather the leavers");
      // The leavers by owner, and by slot within an owner: the runs are reproducible (and
      // in the order the collected keys give).
      const std::vector<int> offsets = owner_offsets(s, nl);
      int owners = 0;
      for (int r = 0; r < size_; ++r) owners += offsets[std::size_t(r) + 1] > offsets[std::size_t(r)];
      const std::uint32_t* idx = owners <= kOwnerScans ? owners_by_scans(s, offsets) : owners_by_sort(s, nl);
      holes_ = idx;  // the leavers' slots in the order they were packed, as PackSorted lists them
      late_gather_ = late && keys == LeaverKeys::other && node_ && node_->all_local() ? idx : nullptr;
      if (late_gather_) {
        send = node_->begin(words(nl), true, std::size_t(rec_.words()), true);
      } else {
        send = send_buffer(nl, keys);
        TraceSpan g("pack: gather the leavers into the buffer", nl * rec_.bytes());
        gather_leavers(s, idx, 0, nl, send);
      }
      thrust::fill(pol, thrust::make_permutation_iterator(d, idx), thrust::make_permutation_iterator(d, idx + nl),
                   kHole);
      Backend::pack_after_main();  // the offsets' copy below follows the scan on the pack stream
    } else {
      late_gather_ = nullptr;
      send = send_buffer(0, keys);  // node copies count every exchange
    }
    // The owners' offsets to the host behind the packing, on the pack stream; complete()
    // waits for them (the sorted way queues their copy with its launch).
    if (nl && !sorting_) {
      copy_offsets();
    } else if (!nl) {
      std::fill(offsets_host_, offsets_host_ + size_ + 1, 0);
    }
    s.holes += std::int64_t(nl);
    // The keys being sorted stay where they are; the next advance collects into the other
    // buffer.
    if (sorting_) cur_ ^= 1;
    sorting_ = false;
    // Room for twice this exchange's leavers next time (the advance collects into it),
    // after the exchanges of steps only: a balance's, the initial one or a restart's move
    // many more particles than the steps after them do.
    buf<std::uint64_t>& next = keys_[cur_];
    if (keys != LeaverKeys::other && (next.size() < 2 * nl || buffer_oversized(next.capacity(), 2 * nl))) {
      TraceSpan t("pack: room for the next keys", 2 * nl * sizeof(std::uint64_t));
      fit_scratch(next, 2 * nl);
    }
    *nl_out = nl;
    return send;
  }

  /// Owners a scan's pack takes one pass over the store each for (owners_by_scans());
  /// beyond them it sorts (owners_by_sort()).
  static constexpr int kOwnerScans = 4;

  /// The scan's way, first: the leavers counted by owner (a histogram of the store's
  /// owners) as the offsets of the owners' runs, ranks + 1 of them, on the host and in
  /// dev_offsets_.
  std::vector<int> owner_offsets(const ParticleStore<Real, Backend>& s, std::size_t nl) {
    TraceSpan c("pack: count the leavers by owner");
    std::vector<unsigned long long> per(static_cast<std::size_t>(size_));
    owner_counts_.resize(std::size_t(size_));
    Backend::histogram(s.slots(), detail::OwnerBins{raw(s.dest), rank_, size_}, size_, HistogramMethod::privatized,
                       raw(owner_counts_));
    Backend::copy_to_host(per.data(), raw(owner_counts_), per.size() * sizeof(unsigned long long));
    std::vector<int> offsets(static_cast<std::size_t>(size_) + 1, 0);
    for (int r = 0; r < size_; ++r) offsets[std::size_t(r) + 1] = offsets[std::size_t(r)] + int(per[std::size_t(r)]);
    if (std::size_t(offsets.back()) != nl)
      throw Error("internal: rank " + std::to_string(rank_) + " counted " + std::to_string(offsets.back()) +
                      " leavers by owner, " + std::to_string(nl) + " in all",
                  3);
    dev_offsets_.resize(size_ + 1);
    Backend::copy_to_device(raw(dev_offsets_), offsets.data(), offsets.size() * sizeof(int));
    return offsets;
  }

  /// The scan's way with few owners: one pass over the store per owner writes that
  /// owner's slots, in slot order, where its run begins in leaver_idx_. The same list as
  /// owners_by_sort() with a quarter of its room and no sort. Returns it.
  const std::uint32_t* owners_by_scans(const ParticleStore<Real, Backend>& s, const std::vector<int>& offsets) {
    const std::size_t nl = std::size_t(offsets.back());
    {
      TraceSpan r("pack: room for the leavers' slots", nl * sizeof(std::uint32_t));
      fit_scratch(leaver_idx_, nl);
      leaver_idx_.resize(nl);
    }
    TraceSpan f("pack: find the leavers, owner by owner");
    const std::uint32_t n = std::uint32_t(s.slots());
    for (int r = 0; r < size_; ++r)
      if (offsets[std::size_t(r) + 1] > offsets[std::size_t(r)])
        thrust::copy_if(Backend::policy(), thrust::counting_iterator<std::uint32_t>(0),
                        thrust::counting_iterator<std::uint32_t>(n), s.dest.begin(),
                        leaver_idx_.begin() + offsets[std::size_t(r)], detail::IsOwner{r});
    return raw(leaver_idx_);
  }

  /// The scan's way with many owners: the leavers' slots and owners listed, then sorted
  /// by owner (stable: the slots keep their order within an owner; owners are below
  /// 2^owner_bits_, one radix pass for up to 256 ranks). Returns the sorted slots.
  const std::uint32_t* owners_by_sort(const ParticleStore<Real, Backend>& s, std::size_t nl) {
    const auto pol = Backend::policy();
    const std::size_t n = s.slots();
    {
      TraceSpan r("pack: room for the leavers' slots", 4 * nl * sizeof(std::uint32_t));
      for (auto* v : {&leaver_idx_, &leaver_dest_, &leaver_idx_alt_, &leaver_dest_alt_}) {
        fit_scratch(*v, nl);
        v->resize(nl);
      }
    }
    {
      TraceSpan f("pack: find the leavers");
      thrust::copy_if(pol, thrust::counting_iterator<std::uint32_t>(0),
                      thrust::counting_iterator<std::uint32_t>(std::uint32_t(n)), s.dest.begin(), leaver_idx_.begin(),
                      detail::IsLeaver{rank_});
      thrust::gather(pol, leaver_idx_.begin(), leaver_idx_.end(), s.dest.begin(), leaver_dest_.begin());
    }
    TraceSpan o("pack: sort the leavers by owner");
    const bool alt = Backend::sort_pairs(raw(leaver_dest_), raw(leaver_dest_alt_), raw(leaver_idx_),
                                         raw(leaver_idx_alt_), nl, owner_bits_);
    return raw(alt ? leaver_idx_alt_ : leaver_idx_);
  }

  /// Packs the leavers of slots idx[first, last) into records [0, last - first) of `out`
  /// (the scan's way), waited for.
  void gather_leavers(ParticleStore<Real, Backend>& s, const std::uint32_t* idx, std::size_t first,
                      std::size_t last, Word* out) {
    thrust::for_each(Backend::policy(), thrust::counting_iterator<std::size_t>(first),
                     thrust::counting_iterator<std::size_t>(last),
                     detail::PackOne<Real>{idx, raw(s.x), raw(s.y), comp_x(s), comp_y(s), raw(s.id), rec_, out, first,
                                           s.carried()});
  }

  /// A sort and gather of collected keys, as pack() prepared it.
  struct SortedPack {
    bool pending = false;  ///< deferred by begin() and not launched yet
    std::uint64_t* keys = nullptr;
    std::size_t nl = 0;
    int begin_bit = 0, shift = 32;  ///< the sort's first bit; keys are (owner << shift | slot)
    Word* send = nullptr;
  };

  /// Queues, on the pack stream: the sort of the collected keys by owner and slot, the
  /// gather of their particles into the send buffer (their slots become holes, listed in
  /// hole_list_), and the owners' offsets' copy to the host. Not waited for: complete()
  /// waits for the copy.
  void launch_sorted(ParticleStore<Real, Backend>& s, const SortedPack& p) {
    const std::uint64_t* sorted = nullptr;
    {
      TraceSpan t("pack: sort the collected keys");
      sorted = Backend::sort_keys(p.keys, raw(keys_alt_), p.nl, p.begin_bit, p.shift + owner_bits_);
    }
    {
      TraceSpan t("pack: gather the leavers");
      thrust::for_each(Backend::pack_policy(), thrust::counting_iterator<std::size_t>(0),
                       thrust::counting_iterator<std::size_t>(p.nl),
                       detail::PackSorted<Real>{sorted, p.nl, size_, raw(s.x), raw(s.y), comp_x(s), comp_y(s),
                                                raw(s.id), raw(s.dest), rec_, p.send, raw(dev_offsets_),
                                                raw(hole_list_), p.shift, s.carried()});
    }
    copy_offsets();
  }
  /// The owners' offsets (dev_offsets_) to the host behind the packing, on the pack stream.
  void copy_offsets() {
    Backend::copy_to_host_async(offsets_host_, raw(dev_offsets_), sizeof(int) * (size_ + 1));
    packed_.record_after_pack();
  }

  /// The runs for ranks reached through MPI into pinned host memory unless MPI takes
  /// device memory (send_stage_ is what MPI sends from).
  void stage_sends(const Word* send) {
    send_stage_ = send;
    // Staged up to the end of the last run that goes through MPI: nothing when node
    // copies carry them all.
    const std::size_t end = remote_end(offsets_);
    if (!gpu_aware_ && end) {
      TraceSpan t("transfer: stage the sends", end * rec_.bytes());
      Word* h = static_cast<Word*>(send_host_.reserve(end * rec_.bytes()));
      // Beside the default stream, where an advance may run now (complete() waited for
      // the packing).
      for_each_remote_run(offsets_, [&](int a, int b) {
        Backend::copy_beside(h + words(a), send + words(a), std::size_t(b - a) * rec_.bytes());
      });
      Backend::wait_beside();
      send_stage_ = h;
    }
  }

  /// The collective part: counts and offsets to every rank, then the runs, by node copies
  /// into recv_ or by MPI (into recv_host_ when staged). Returns how many arrived.
  /// `direct_ok`: the exchange writes its arrivals itself, so the rounds may write those
  /// past the holes straight from the peers' windows (direct_).
  std::size_t send_and_receive(ParticleStore<Real, Backend>& s, std::size_t holes, bool direct_ok) {
    // Each pair's count and, for node copies, where the run starts in the sender's sends,
    // whether the sender replaced its buffer (then the node's handles travel) and whether
    // its sends go in rounds.
    const int changed = node_ && node_->changed() ? 1 : 0;
    const int window = node_ ? node_->window_info() : 0;
    for (int r = 0; r < size_; ++r) {
      send_info_[kInfo * std::size_t(r)] = offsets_[r + 1] - offsets_[r];
      send_info_[kInfo * std::size_t(r) + 1] = offsets_[r];
      send_info_[kInfo * std::size_t(r) + 2] = changed;
      send_info_[kInfo * std::size_t(r) + 3] = window;
    }
    settle();
    {
      TraceSpan t("mpi: counts (alltoall)");
      MPI_Alltoall(send_info_.data(), kInfo, MPI_INT, recv_info_.data(), kInfo, MPI_INT, comm_);
    }
    bool any_changed = false, all_windowed = true;
    int rounds = 0;  // the same on every rank of the node: each told every rank its window
    for (int r = 0; r < size_; ++r) {
      recv_offsets_[r + 1] = recv_offsets_[r] + recv_count(r);
      any_changed = any_changed || recv_info_[kInfo * std::size_t(r) + 2] != 0;
      if (node_ && node_->same_node(r))
        rounds = std::max(rounds, NodePeers<Word, Backend>::rounds_of(recv_info_[kInfo * std::size_t(r) + 3]));
      if (recv_count(r) && recv_info_[kInfo * std::size_t(r) + 3] == 0) all_windowed = false;
    }
    const std::size_t nr = std::size_t(recv_offsets_[size_]);
    // Every arrival comes in rounds from a rank of this node: those past the holes need no
    // arrivals' buffer, the rounds write them into the store from the peers' windows (the
    // holes are the leavers' slots, which this rank's own rounds may not have gathered
    // yet: their arrivals wait in recv_).
    direct_ = direct_ok && rounds > 0 && all_windowed && node_->all_local();
    const std::size_t fill = std::min(nr, holes);
    if (node_ && node_->publish(any_changed)) ++stats_.handle_exchanges;  // any_changed: the same on every rank
    {
      const std::size_t buffered = direct_ ? fill : nr;
      TraceSpan t("mpi: room for the arrivals", buffered * rec_.bytes());
      // Kept from exchange to exchange (buffer_policy.hpp).
      fit_scratch(recv_, words(buffered));
      const std::size_t end = remote_end(recv_offsets_);  // as for the sends
      recv_host_ =
          !gpu_aware_ && end ? static_cast<Word*>(recv_host_buffer_.reserve(end * rec_.bytes())) : nullptr;
    }
    // An exchange in rounds grows the store now: beside the senders' gathers of their
    // first windows (pack()'s `late`) instead of after them.
    if (rounds > 0) {
      room_ = make_room(s, nr, fill);
      room_made_ = true;
    }
    Word* recv_ptr = recv_host_ ? recv_host_ : raw(recv_);
    const MPI_Datatype type = record_type();
    requests_.clear();
    bool copies = false;
    for (int r = 0; r < size_; ++r) {
      const int c = recv_count(r);
      if (!c) continue;
      if (by_node_copy(r)) {
        node_->copy_from(r, words(recv_info_[kInfo * std::size_t(r) + 1]), words(c), raw(recv_),
                         words(recv_offsets_[r]), recv_info_[kInfo * std::size_t(r) + 3]);
        ++stats_.node_copies;
        copies = true;
      } else {
        requests_.emplace_back();
        MPI_Irecv(recv_ptr + words(recv_offsets_[r]), c, type, r, kTag, comm_, &requests_.back());
      }
    }
    for (int r = 0; r < size_; ++r)
      if (send_count(r) && !by_node_copy(r)) {
        requests_.emplace_back();
        MPI_Isend(send_stage_ + words(offsets_[r]), send_count(r), type, r, kTag, comm_, &requests_.back());
        ++stats_.messages;
      }
    if (node_) {
      // Collective over the node. The gather reads the store as it is now (it may have
      // grown since the pack).
      const std::size_t rw = std::size_t(rec_.words());
      const auto gather = [&](Word* window, std::size_t first, std::size_t count) {
        gather_leavers(s, late_gather_, first / rw, (first + count) / rw, window);
      };
      const auto unpack = [&](const Word* window, std::size_t at, std::size_t count) {
        TraceSpan u("unpack: write arrivals from a window", count * sizeof(Word));
        auto one = unpacker(s, room_);
        one.in = window;
        one.first = at / rw;
        thrust::for_each(Backend::policy(), thrust::counting_iterator<std::size_t>(at / rw),
                         thrust::counting_iterator<std::size_t>((at + count) / rw), one);
      };
      node_->rounds(rounds, gather, direct_ ? words(fill) : SIZE_MAX, unpack);
      if (rounds) ++stats_.window_exchanges;
    }
    {
      TraceSpan t("mpi: messages (waitall)");
      MPI_Waitall(int(requests_.size()), requests_.data(), MPI_STATUSES_IGNORE);
    }
    // The node copies are not waited for: the unpack after them waits for them on the device.
    if (copies) Backend::after_beside();
    return nr;
  }

  /// Room in the store for the nr arrivals: the first `fill` holes of this exchange's list
  /// (holes_), then slots after the store's used ones. Returns where they go.
  Arrivals make_room(ParticleStore<Real, Backend>& s, std::size_t nr, std::size_t fill) {
    Arrivals a{nr, fill, s.slots(), holes_};
    if (!nr) return a;
    if (nr > fill) {
      TraceSpan t("unpack: room in the store", (nr - fill) * s.bytes_per_slot());
      s.resize(a.base + nr - fill, rank_);
    }
    s.holes -= std::int64_t(fill);
    return a;
  }
  /// Writes the arrivals in recv_ where make_room() put them; or, without `launch`, leaves
  /// that to the caller (unpacker()).
  void write_arrivals(ParticleStore<Real, Backend>& s, const Arrivals& a, bool launch) {
    if (!a.count) return;
    if (!launch) {
      left_to_caller_ = a.count;
      return;
    }
    TraceSpan t("unpack: write the arrivals");
    // Not waited for: what reads the store next runs after it on the same stream, and the
    // next exchange waits for it before it receives into recv_ again (settle()).
    thrust::for_each(Backend::policy_nosync(), thrust::counting_iterator<std::size_t>(0),
                     thrust::counting_iterator<std::size_t>(a.count), unpacker(s, a));
    unpacked();
  }

  /// Stops an exchange that follows arrivals left to the caller and never written (their
  /// slots hold anything): before it reads the store.
  void refuse_unwritten() const {
    if (left_to_caller_)
      throw Error("internal: " + std::to_string(left_to_caller_) +
                  " arrivals of the last exchange were left to the caller to write and never written");
  }

  /// Waits for what the last exchange left running: its unpack, which reads recv_ (and
  /// follows the copies into it), and its node copies, which read the peers' buffers
  /// (NodePeers::finish(), before the counts, so that no peer reuses a buffer that is
  /// still read). Not for what was queued after them (an advance).
  void settle() {
    refuse_unwritten();
    if (unpack_pending_) {
      TraceSpan t("unpack: wait for the last exchange's");
      unpacked_.wait();
      unpack_pending_ = false;
    }
    if (node_) node_->finish();
  }

  /// Device and pinned host memory the exchange holds now.
  std::size_t buffer_bytes() const {
    return (keys_[0].capacity() + keys_[1].capacity() + keys_alt_.capacity() + arrival_keys_.capacity()) *
               sizeof(std::uint64_t) +
           (leaver_idx_.capacity() + leaver_dest_.capacity() + leaver_idx_alt_.capacity() +
            leaver_dest_alt_.capacity() + hole_list_.capacity() + dev_offsets_.capacity()) * sizeof(int) +
           owner_counts_.capacity() * sizeof(unsigned long long) +
           (send_.capacity() + recv_.capacity()) * sizeof(Word) + send_host_.bytes() +
           recv_host_buffer_.bytes() + (node_ ? node_->buffer_bytes() : 0);
  }

  /// Words of `n` records.
  std::size_t words(std::size_t n) const { return n * std::size_t(rec_.words()); }
  std::size_t words(int n) const { return words(std::size_t(n)); }

  int send_count(int r) const { return send_info_[kInfo * std::size_t(r)]; }
  int recv_count(int r) const { return recv_info_[kInfo * std::size_t(r)]; }
  /// Whether rank r's runs go by node copies rather than MPI.
  bool by_node_copy(int r) const { return node_ && node_->local(r); }

  /// The buffer the `n` leavers are packed into: the node copies' exported one when on
  /// (with room to spare for the steps' exchanges, none for the others').
  Word* send_buffer(std::size_t n, LeaverKeys keys) {
    if (node_) return node_->begin(words(n), keys == LeaverKeys::other, std::size_t(rec_.words()));
    fit_scratch(send_, words(n));
    return raw(send_);
  }

  /// Calls f(first, last) for each maximal range of `offsets`' runs (rank r's run is
  /// [offsets[r], offsets[r + 1])) that goes through MPI rather than node copies.
  template <class F>
  void for_each_remote_run(const std::vector<int>& offsets, F f) const {
    int first = -1;
    for (int r = 0; r <= size_; ++r) {
      const bool remote = r < size_ && !by_node_copy(r);
      if (remote && first < 0) first = offsets[r];
      if (!remote && first >= 0) {
        if (offsets[r] > first) f(first, offsets[r]);
        first = -1;
      }
    }
  }
  /// Where the last run through MPI (for_each_remote_run) ends; 0 when there is none.
  std::size_t remote_end(const std::vector<int>& offsets) const {
    std::size_t end = 0;
    for_each_remote_run(offsets, [&](int, int b) { end = std::max(end, std::size_t(b)); });
    return end;
  }
  static Real* comp_x(ParticleStore<Real, Backend>& s) { return s.compensated ? raw(s.cx) : nullptr; }
  static Real* comp_y(ParticleStore<Real, Backend>& s) { return s.compensated ? raw(s.cy) : nullptr; }

  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
  bool gpu_aware_;
  /// One record as an MPI type (record_type()), made again when the record's size changes.
  MPI_Datatype type_ = MPI_DATATYPE_NULL;
  std::size_t type_bytes_ = 0;
  MPI_Datatype record_type() {
    if (type_ != MPI_DATATYPE_NULL && type_bytes_ == rec_.bytes()) return type_;
    if (type_ != MPI_DATATYPE_NULL) MPI_Type_free(&type_);
    type_bytes_ = rec_.bytes();
    MPI_Type_contiguous(int(type_bytes_), MPI_BYTE, &type_);
    MPI_Type_commit(&type_);
    return type_;
  }
  int owner_bits_ = 1;    ///< bits of the largest rank (at least 1)
  int key_shift_ = 32;    ///< the advance's keys are (owner << key_shift_ | slot)
  /// The advance's keys, two buffers: the exchange sorts one while the next advance
  /// collects into the other (keys_[cur_]).
  buf<std::uint64_t> keys_[2] = {buf<std::uint64_t>(4096), buf<std::uint64_t>(4096)}, keys_alt_;
  int cur_ = 0;
  bool sorting_ = false;  ///< this pack sorts keys_[cur_]
  buf<std::uint64_t> arrival_keys_;  ///< the arrivals' advance's keys (arrival_keys)
  buf<std::uint32_t> leaver_idx_, leaver_dest_, leaver_idx_alt_, leaver_dest_alt_;  ///< the scan's way
  buf<std::uint32_t> hole_list_;  ///< the collected way's list of the holes its leavers left
  const std::uint32_t* holes_ = nullptr;  ///< this exchange's holes, in packing order (either way's list)
  buf<int> dev_offsets_;
  buf<unsigned long long> owner_counts_;  ///< the scan's leavers by owner (owners_by_scans())
  buf<Word> send_, recv_;  ///< records of rec_.words() words
  typename Backend::HostBuffer send_host_, recv_host_buffer_;
  Word* recv_host_ = nullptr;  ///< this exchange's staged arrivals (null: none, or MPI takes device memory)
  std::vector<int> send_info_, recv_info_, offsets_, recv_offsets_;  ///< info: kInfo ints a rank
  const Word* send_stage_ = nullptr;
  std::unique_ptr<NodePeers<Word, Backend>> node_;
  Record rec_{};  ///< this exchange's record layout
  std::vector<MPI_Request> requests_;
  bool unpack_pending_ = false;  ///< the last unpack was launched and not waited for
  std::size_t left_to_caller_ = 0;  ///< arrivals complete(..., by_caller) left to the caller, not yet written
  typename Backend::Marker packed_, unpacked_;  ///< after the owners' counts' copy; after the unpack
  typename Backend::HostBuffer offsets_pinned_;  ///< holds offsets_host_ (pinned: copied into behind the packing)
  int* offsets_host_ = nullptr;                  ///< the owners' offsets as the packing wrote them
  Word* send_ptr_ = nullptr;  ///< the buffer begin() packed into
  std::size_t nl_ = 0;        ///< begin()'s leavers
  bool compact_ = false;      ///< begin() removed the holes
  bool keys_in_order_ = false;  ///< the collected keys are in slot order (one launch of an in-order backend)
  SortedPack deferred_;  ///< the sort and gather begin() left to launch_pack()
  /// The leavers' slots in packing order when this exchange's gather is left to its rounds
  /// (pack()'s `late`); null otherwise.
  const std::uint32_t* late_gather_ = nullptr;
  Arrivals room_{};          ///< where this exchange's arrivals go (make_room())
  bool room_made_ = false;   ///< send_and_receive() made room_ already
  bool direct_ = false;      ///< the rounds wrote the arrivals past the holes (send_and_receive())
  MigrationStats stats_;
};

}  // namespace drift
