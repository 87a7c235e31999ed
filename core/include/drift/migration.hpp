// Moving particles to their owners (paper §2.1): leavers are found and packed
// on the device into one buffer ordered by destination rank, staged to the
// host in one copy (unless MPI takes device memory), exchanged with MPI, and
// appended to the store. Destinations are global ranks from the SliceGrid, so
// a particle may cross any number of subdomains in one step.
#pragma once

#include <mpi.h>

#include <algorithm>
#include <cstdint>
#include <vector>

#include <thrust/binary_search.h>
#include <thrust/copy.h>
#include <thrust/count.h>
#include <thrust/fill.h>
#include <thrust/for_each.h>
#include <thrust/gather.h>
#include <thrust/iterator/counting_iterator.h>
#include <thrust/iterator/permutation_iterator.h>
#include <thrust/sort.h>
#include <thrust/transform.h>

#include "drift/engine.hpp"
#include "drift/particles.hpp"
#include "drift/timers.hpp"

namespace drift {

namespace detail {

struct IsLeaver {
  int rank;
  DRIFT_INLINE bool operator()(int d) const { return d != rank && d != kHole; }
};

template <class Real>
struct PackOne {
  const Real *x, *y, *cx, *cy;  ///< cx, cy null without compensation
  const std::uint64_t* id;
  DRIFT_INLINE PackedParticle<Real> operator()(std::uint32_t i) const {
    return {x[i], y[i], cx ? cx[i] : Real(0), cy ? cy[i] : Real(0), id[i]};
  }
};

/// Packs the leaver of sorted key k (owner << 32 | slot), marks its slot a hole, and
/// writes the offsets of the owners' runs (the first key of each owner; `ranks` + 1 entries).
template <class Real>
struct PackSorted {
  const std::uint64_t* keys;
  std::size_t n;
  int ranks;
  const Real *x, *y, *cx, *cy;  ///< cx, cy null without compensation
  const std::uint64_t* id;
  int* dest;
  PackedParticle<Real>* out;
  int* offsets;
  DRIFT_INLINE void operator()(std::size_t k) const {
    const std::uint64_t key = keys[k];
    const std::uint32_t i = std::uint32_t(key);
    const int d = int(key >> 32);
    out[k] = {x[i], y[i], cx ? cx[i] : Real(0), cy ? cy[i] : Real(0), id[i]};
    dest[i] = kHole;
    const int before = k == 0 ? -1 : int(keys[k - 1] >> 32);
    for (int r = before + 1; r <= d; ++r) offsets[r] = int(k);
    if (k + 1 == n)
      for (int r = d + 1; r <= ranks; ++r) offsets[r] = int(n);
  }
};

template <class Real>
struct UnpackOne {
  const PackedParticle<Real>* in;
  Real *x, *y, *cx, *cy;  ///< cx, cy null without compensation
  std::uint64_t* id;
  int* dest;
  std::size_t base;
  int rank;
  DRIFT_INLINE void operator()(std::size_t i) const {
    const PackedParticle<Real> p = in[i];
    x[base + i] = p.x;
    y[base + i] = p.y;
    if (cx) {
      cx[base + i] = p.cx;
      cy[base + i] = p.cy;
    }
    id[base + i] = p.id;
    dest[base + i] = rank;
  }
};

}  // namespace detail

/// Buffers and the communicator of the exchange, reused from step to step.
template <class Real, class Backend>
class Migrator {
 public:
  template <class T>
  using vec = typename Backend::template vector<T>;
  using Packed = PackedParticle<Real>;

  /// `comm` is the engine's own communicator; `gpu_aware` hands device buffers to MPI.
  Migrator(MPI_Comm comm, bool gpu_aware) : comm_(comm), gpu_aware_(gpu_aware || Backend::memory_is_host) {
    MPI_Comm_rank(comm_, &rank_);
    MPI_Comm_size(comm_, &size_);
    MPI_Type_contiguous(int(sizeof(Packed)), MPI_BYTE, &type_);
    MPI_Type_commit(&type_);
    recv_offsets_.assign(size_ + 1, 0);
    send_counts_.resize(size_);
    recv_counts_.resize(size_);
    offsets_.resize(size_ + 1);
    stats_.gpu_aware = gpu_aware && !Backend::memory_is_host;
  }
  ~Migrator() { MPI_Type_free(&type_); }
  Migrator(const Migrator&) = delete;
  Migrator& operator=(const Migrator&) = delete;

  /// Room for the advance to collect the leavers into (Backend::transform_select): keys
  /// (owner << 32 | slot), `*room` of them. It grows with the leavers seen.
  std::uint64_t* leaver_keys(std::size_t* room) {
    *room = keys_.size();
    return raw(keys_);
  }

  /// Sends every particle whose dest is another rank to that rank and appends the
  /// arrivals. Leavers' slots become holes; with `compact` the holes are removed
  /// before the arrivals are appended (collective). `leavers`, when >= 0, is the
  /// number of leavers already known (counted by the advance), saving a pass; with
  /// `collected` the advance also left their keys in leaver_keys(), so the exchange
  /// sorts those and packs, with no pass over the store at all.
  void exchange(ParticleStore<Real, Backend>& s, bool compact, PhaseTimers& timers, std::int64_t leavers = -1,
                bool collected = false) {
    const auto pol = Backend::policy();
    const std::size_t n = s.slots();
    std::size_t nl = 0;
    {
      ScopedPhase t(timers, Phase::pack);
      auto d = s.dest.begin();
      nl = leavers >= 0 ? std::size_t(leavers)
                        : std::size_t(thrust::count_if(pol, d, d + n, detail::IsLeaver{rank_}));
      if (nl && collected && leavers >= 0 && nl <= keys_.size()) {
        // Sorted keys order the leavers by owner and, within an owner, by slot: the order
        // of the stable sort below, so both ways give the same runs.
        thrust::sort(pol, keys_.begin(), keys_.begin() + std::ptrdiff_t(nl));
        send_.resize(nl);
        dev_offsets_.resize(size_ + 1);
        thrust::for_each(
            pol, thrust::counting_iterator<std::size_t>(0), thrust::counting_iterator<std::size_t>(nl),
            detail::PackSorted<Real>{raw(keys_), nl, size_, raw(s.x), raw(s.y), comp_x(s), comp_y(s),
                                     raw(s.id), raw(s.dest), raw(send_), raw(dev_offsets_)});
        s.holes += std::int64_t(nl);
      } else if (nl) {
        leaver_idx_.resize(nl);
        leaver_dest_.resize(nl);
        thrust::copy_if(pol, thrust::counting_iterator<std::uint32_t>(0),
                        thrust::counting_iterator<std::uint32_t>(std::uint32_t(n)), d, leaver_idx_.begin(),
                        detail::IsLeaver{rank_});
        thrust::gather(pol, leaver_idx_.begin(), leaver_idx_.end(), d, leaver_dest_.begin());
        // Stable: leavers keep storage order within a destination, so runs are reproducible.
        thrust::stable_sort_by_key(pol, leaver_dest_.begin(), leaver_dest_.end(), leaver_idx_.begin());
        send_.resize(nl);
        thrust::transform(pol, leaver_idx_.begin(), leaver_idx_.end(), send_.begin(),
                          detail::PackOne<Real>{raw(s.x), raw(s.y), comp_x(s), comp_y(s), raw(s.id)});
        thrust::fill(pol, thrust::make_permutation_iterator(d, leaver_idx_.begin()),
                     thrust::make_permutation_iterator(d, leaver_idx_.end()), kHole);
        s.holes += std::int64_t(nl);
        dev_offsets_.resize(size_ + 1);
        thrust::lower_bound(pol, leaver_dest_.begin(), leaver_dest_.end(), thrust::counting_iterator<int>(0),
                            thrust::counting_iterator<int>(size_ + 1), dev_offsets_.begin());
      }
      // Room for twice this exchange's leavers next time (the advance collects into it).
      if (keys_.size() < 2 * nl) keys_.resize(2 * nl);
    }
    const Packed* send_ptr = raw(send_);
    {
      ScopedPhase t(timers, Phase::transfer);
      if (nl)
        Backend::copy_to_host(offsets_.data(), raw(dev_offsets_), sizeof(int) * (size_ + 1));
      else
        std::fill(offsets_.begin(), offsets_.end(), 0);
      if (!gpu_aware_ && nl) {
        void* h = send_host_.reserve(nl * sizeof(Packed));
        Backend::copy_to_host(h, send_ptr, nl * sizeof(Packed));
        send_ptr = static_cast<const Packed*>(h);
      }
    }
    if (compact) {
      ScopedPhase t(timers, Phase::resort);
      s.remove_holes();
    }

    std::vector<int>& recv_offsets = recv_offsets_;
    Packed* recv_ptr = nullptr;
    std::size_t nr = 0;
    {
      ScopedPhase t(timers, Phase::mpi);
      for (int r = 0; r < size_; ++r) send_counts_[r] = offsets_[r + 1] - offsets_[r];
      MPI_Alltoall(send_counts_.data(), 1, MPI_INT, recv_counts_.data(), 1, MPI_INT, comm_);
      for (int r = 0; r < size_; ++r) recv_offsets[r + 1] = recv_offsets[r] + recv_counts_[r];
      nr = std::size_t(recv_offsets[size_]);
      if (gpu_aware_) {
        recv_.resize(nr);
        recv_ptr = raw(recv_);
      } else {
        recv_ptr = static_cast<Packed*>(recv_host_.reserve(nr * sizeof(Packed)));
      }
      requests_.clear();
      for (int r = 0; r < size_; ++r)
        if (recv_counts_[r]) {
          requests_.emplace_back();
          MPI_Irecv(recv_ptr + recv_offsets[r], recv_counts_[r], type_, r, kTag, comm_, &requests_.back());
        }
      for (int r = 0; r < size_; ++r)
        if (send_counts_[r]) {
          requests_.emplace_back();
          MPI_Isend(send_ptr + offsets_[r], send_counts_[r], type_, r, kTag, comm_, &requests_.back());
          ++stats_.messages;
        }
      MPI_Waitall(int(requests_.size()), requests_.data(), MPI_STATUSES_IGNORE);
    }
    if (nr && !gpu_aware_) {
      ScopedPhase t(timers, Phase::transfer);
      recv_.resize(nr);
      Backend::copy_to_device(raw(recv_), recv_ptr, nr * sizeof(Packed));
    }
    {
      ScopedPhase t(timers, Phase::unpack);
      if (nr) {
        const std::size_t base = s.slots();
        s.resize(base + nr, rank_);
        thrust::for_each(pol, thrust::counting_iterator<std::size_t>(0),
                         thrust::counting_iterator<std::size_t>(nr),
                         detail::UnpackOne<Real>{raw(recv_), raw(s.x), raw(s.y), comp_x(s), comp_y(s),
                                                 raw(s.id), raw(s.dest), base, rank_});
      }
    }
    ++stats_.exchanges;
    stats_.sent += std::int64_t(nl);
    stats_.received += std::int64_t(nr);
  }

  const MigrationStats& stats() const { return stats_; }

 private:
  static constexpr int kTag = 7101;
  static Real* comp_x(ParticleStore<Real, Backend>& s) { return s.compensated ? raw(s.cx) : nullptr; }
  static Real* comp_y(ParticleStore<Real, Backend>& s) { return s.compensated ? raw(s.cy) : nullptr; }

  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
  bool gpu_aware_;
  MPI_Datatype type_;
  vec<std::uint64_t> keys_ = vec<std::uint64_t>(4096);
  vec<std::uint32_t> leaver_idx_;
  vec<int> leaver_dest_, dev_offsets_;
  vec<Packed> send_, recv_;
  typename Backend::HostBuffer send_host_, recv_host_;
  std::vector<int> send_counts_, recv_counts_, offsets_, recv_offsets_;
  std::vector<MPI_Request> requests_;
  MigrationStats stats_;
};

}  // namespace drift
