// The OpenMP backend: Thrust's OMP system on host memory. Compiled by the host
// compiler; the same algorithm templates are instantiated for CudaBackend by nvcc.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <numeric>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#include <unistd.h>
#endif

#include <thrust/fill.h>
#include <thrust/for_each.h>
#include <thrust/iterator/counting_iterator.h>
#include <thrust/system/omp/execution_policy.h>
#include <thrust/sort.h>
#include <thrust/system/omp/vector.h>

#include "drift/detail/histogram.hpp"
#include "drift/detail/no_init.hpp"
#include "drift/detail/select.hpp"

namespace drift {

namespace detail {
/// Whether a kernel gives `block(first, m, out)`: its values for [first, first + m).
template <class F, class = void>
struct has_block : std::false_type {};
template <class F>
struct has_block<F, std::void_t<decltype(std::declval<const F&>().block(std::size_t(0), 0, (int*)nullptr))>>
    : std::true_type {};

/// Orders keys by their bits from `shift` up.
struct HighBitsLess {
  int shift;
  bool operator()(std::uint64_t a, std::uint64_t b) const { return (a >> shift) < (b >> shift); }
};
}  // namespace detail

struct OmpBackend {
  static constexpr const char* name = "omp";
  template <class T>
  using vector = thrust::omp::vector<T>;
  /// A vector whose new elements are left unset (NoInit): for buffers written before read.
  template <class T>
  using buffer = thrust::omp::vector<T, NoInit<thrust::omp::allocator<T>>>;
  static auto policy() { return thrust::omp::par; }
  /// The same: the host's algorithms end when they return.
  static auto policy_nosync() { return thrust::omp::par; }
  /// Backend memory is host memory: MPI reads it directly and staging copies are skipped.
  static constexpr bool memory_is_host = true;

  /// Host staging buffer (unused by this backend: memory_is_host).
  class HostBuffer {
   public:
    void* reserve(std::size_t bytes) {
      if (bytes > buf_.size()) buf_.resize(bytes);
      return buf_.data();
    }
    std::size_t bytes() const { return buf_.capacity(); }

   private:
    std::vector<char> buf_;
  };

  static void copy_to_host(void* dst, const void* src, std::size_t bytes) {
    if (bytes) std::memcpy(dst, src, bytes);
  }
  static void copy_to_device(void* dst, const void* src, std::size_t bytes) {
    if (bytes) std::memcpy(dst, src, bytes);
  }
  static void copy_to_host_async(void* dst, const void* src, std::size_t bytes) { copy_to_host(dst, src, bytes); }
  /// The device of the calling thread, for a host thread of the caller's own to use too
  /// (frames read ahead: grid_engine.hpp): here there is only the host.
  static int current_device() { return 0; }
  static void use_device(int) {}
  /// Copies within backend memory.
  static void copy_within(void* dst, const void* src, std::size_t bytes) {
    if (bytes) std::memcpy(dst, src, bytes);
  }
  /// Backend memory this process may still take: the host's available physical memory.
  static std::size_t available_bytes() {
    const long pages = sysconf(_SC_AVPHYS_PAGES), size = sysconf(_SC_PAGESIZE);
    return pages > 0 && size > 0 ? std::size_t(pages) * std::size_t(size) : std::size_t(-1);
  }
  /// Copies beside the kernels (CudaBackend::copy_beside): on the host, done when it returns.
  static void copy_beside(void* dst, const void* src, std::size_t bytes) {
    if (bytes) std::memcpy(dst, src, bytes);
  }
  static void wait_beside() {}
  static void after_beside() {}
  /// The pack's own queue (CudaBackend::pack_stream): the host's work is in order anyway.
  static auto pack_policy() { return policy(); }
  static void pack_after_main() {}
  static void main_after_pack() {}
  /// A point in the queued work (CudaBackend::Marker): on the host all work is done when
  /// it returns.
  class Marker {
   public:
    void record() {}
    void record_after_pack() {}
    void wait() {}
  };
  /// The counts of a selection's two parts (select_begin .. selected).
  static std::size_t* select_total() {
    static std::size_t total[2] = {0, 0};
    return total;
  }
  /// Counts the bin map over particles [0, n) into counts[0, nbins) (overwritten).
  /// privatized: one array per thread, merged at the end; reduction: an OpenMP array
  /// reduction over all bins at once; atomic: one atomic increment per count.
  template <class Bins>
  static void histogram(std::size_t n, const Bins& bins, int nbins, HistogramMethod m,
                        unsigned long long* counts) {
    thrust::fill(policy(), counts, counts + nbins, 0ull);
    if (m == HistogramMethod::atomic) {
      thrust::for_each(policy(), thrust::counting_iterator<std::size_t>(0),
                       thrust::counting_iterator<std::size_t>(n), AtomicHistogramKernel<Bins>{bins, counts});
    } else if (m == HistogramMethod::reduction) {
      const std::int64_t nn = std::int64_t(n);
#pragma omp parallel for schedule(static) reduction(+ : counts[:nbins])
      for (std::int64_t i = 0; i < nn; ++i) bins(std::size_t(i), [counts](int b) { ++counts[b]; });
    } else {
#pragma omp parallel
      {
        std::vector<unsigned long long> mine(std::size_t(nbins), 0ull);
        unsigned long long* c = mine.data();
        const std::int64_t nn = std::int64_t(n);
#pragma omp for schedule(static) nowait
        for (std::int64_t i = 0; i < nn; ++i) bins(std::size_t(i), [c](int b) { ++c[b]; });
#pragma omp critical(drift_histogram_merge)
        for (int b = 0; b < nbins; ++b) counts[b] += mine[std::size_t(b)];
      }
    }
  }

  /// Slots per block of transform_select: f runs over a block as one vectorised loop
  /// (`omp simd`), or as its own `f.block(first, m, out)` when it has one (a kernel whose
  /// work has loops inside, which the compiler cannot vectorise around), and the selection
  /// is a second, scalar pass over the block's results.
  static constexpr std::size_t kSelectBlock = 512;

  /// Runs f(i) for every i in [0, n); f returns a destination (>= 0) to select i, or -1.
  /// Returns how many were selected and writes the first `cap` of them to `keys` as
  /// (destination << shift | i) (i < 2^shift, shift <= 32), in increasing i (each thread's
  /// static range of blocks in turn; keys may be null when cap is 0). f must not depend
  /// on the order of the i: a block's calls run as one SIMD loop.
  template <class F>
  static std::size_t transform_select(std::size_t n, const F& f, std::uint64_t* keys, std::size_t cap,
                                      int shift = 32) {
    select_begin();
    select(n, f, keys, cap, shift);
    return selected();
  }
  /// transform_select in launches (select.hpp): select_begin() starts a selection of two
  /// parts, each select() appends the keys (destination << shift | slot(i)) of its launch
  /// to part `part`, after that part's earlier launches' (`cap` in all), and selected()
  /// returns part 0's count (and part 1's in *other). On the host each launch has finished
  /// when it returns.
  static void select_begin() { select_total()[0] = select_total()[1] = 0; }
  template <class F, class Slot = SlotIsIndex>
  static void select(std::size_t n, const F& f, std::uint64_t* keys, std::size_t cap, int shift,
                     Slot slot = {}, int part = 0) {
    const std::int64_t blocks = std::int64_t((n + kSelectBlock - 1) / kSelectBlock);
    const auto run_block = [&](std::int64_t b, int* d) {
      const std::size_t first = std::size_t(b) * kSelectBlock;
      const int m = int(std::min(kSelectBlock, n - first));
      if constexpr (detail::has_block<F>::value && std::is_same_v<Slot, SlotIsIndex>) {
        f.block(first, m, d);
      } else {
#pragma omp simd
        for (int j = 0; j < m; ++j) d[j] = f(first + std::size_t(j));
      }
      return m;
    };
#ifdef _OPENMP
    const std::size_t threads = static_cast<std::size_t>(omp_get_max_threads());
#else
    const std::size_t threads = 1;
#endif
    std::size_t& part_total = select_total()[part];
    const std::size_t start = part_total;
    const bool room = cap > start;
    std::vector<std::vector<std::uint64_t>> parts(threads);
    std::vector<std::size_t> counts(threads, 0);
#pragma omp parallel
    {
#ifdef _OPENMP
      const std::size_t me = static_cast<std::size_t>(omp_get_thread_num());
#else
      const std::size_t me = 0;
#endif
      std::vector<std::uint64_t>& mine = parts[me];
      int d[kSelectBlock];
      std::size_t count = 0;
#pragma omp for schedule(static)
      for (std::int64_t b = 0; b < blocks; ++b) {
        const int m = run_block(b, d);
        const std::size_t first = std::size_t(b) * kSelectBlock;
        int largest = -1;  // most blocks select nothing: one vectorised pass says so
#pragma omp simd reduction(max : largest)
        for (int j = 0; j < m; ++j) largest = d[j] > largest ? d[j] : largest;
        if (largest < 0) continue;
        for (int j = 0; j < m; ++j)
          if (d[j] >= 0) {
            if (room) mine.push_back((std::uint64_t(d[j]) << shift) | std::uint64_t(slot(first + std::size_t(j))));
            ++count;
          }
      }
      counts[me] = count;
    }
    std::size_t total = start;
    if (!room) {
      part_total = start + std::accumulate(counts.begin(), counts.end(), std::size_t(0));
      return;
    }
    for (const auto& mine : parts)
      for (std::uint64_t k : mine) {
        if (total < cap) keys[total] = k;
        ++total;
      }
    part_total = total;
  }
  static std::size_t selected(std::size_t* other = nullptr) {
    if (other) *other = select_total()[1];
    return select_total()[0];
  }

  /// A launch writes its keys in increasing index: in slot order over any store whose
  /// slots fit the keys' 32 bits (CudaBackend::select_ordered_bits).
  static constexpr int select_ordered_bits = 32;

  /// No library histogram on the host (the CUDA backend has CUB's).
  static constexpr bool has_library_histogram = false;
  static void library_histogram(const double*, std::size_t, double, double, int, unsigned long long*) {}
  static void synchronize() {}

  static std::string device_name();
  /// Sorts keys[0, n) stably by their bits [begin_bit, end_bit) (the bits from end_bit up
  /// must be zero); `alt` is room for n more. Returns where the sorted keys are: a range
  /// of up to kCountingSortBits bits (an exchange's owners) by one counting pass into
  /// `alt`, a wider one by a merge sort in place (`keys`).
  static constexpr int kCountingSortBits = 12;
  static const std::uint64_t* sort_keys(std::uint64_t* keys, std::uint64_t* alt, std::size_t n, int begin_bit,
                                        int end_bit) {
    if (end_bit - begin_bit > kCountingSortBits) {
      thrust::stable_sort(policy(), keys, keys + n, detail::HighBitsLess{begin_bit});
      return keys;
    }
    const std::uint64_t digits = std::uint64_t(1) << (end_bit - begin_bit);
    std::vector<std::size_t> start(std::size_t(digits) + 1, 0);
    for (std::size_t i = 0; i < n; ++i) ++start[std::size_t(keys[i] >> begin_bit) + 1];
    for (std::size_t b = 1; b <= digits; ++b) start[b] += start[b - 1];
    for (std::size_t i = 0; i < n; ++i) alt[start[std::size_t(keys[i] >> begin_bit)]++] = keys[i];
    return alt;
  }
  /// Sorts the pairs (keys[i], vals[i]), i < n, by key, stably (keys' bits from `end_bit` up
  /// must be zero); `keys_alt` and `vals_alt` are unused. Returns false: the sorted pairs
  /// are in `keys` and `vals`.
  static bool sort_pairs(std::uint32_t* keys, std::uint32_t*, std::uint32_t* vals, std::uint32_t*, std::size_t n,
                         int) {
    thrust::stable_sort_by_key(policy(), keys, keys + n, vals);
    return false;
  }
  /// Bytes the backend could still allocate (0 = unknown).
  static std::size_t free_memory() {
    return 0;
  }
};

}  // namespace drift
