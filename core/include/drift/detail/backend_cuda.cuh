// The CUDA backend: Thrust's CUDA system. Only nvcc-compiled files include this.
#pragma once

#include <cuda_runtime.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <string>
#include <type_traits>
#include <vector>

#include <thrust/fill.h>
#include <thrust/for_each.h>
#include <thrust/iterator/counting_iterator.h>
#include <thrust/system/cuda/execution_policy.h>
#include <thrust/system/cuda/vector.h>
#include <cub/block/block_reduce.cuh>
#include <cub/device/device_histogram.cuh>
#include <cub/device/device_radix_sort.cuh>
#include <cub/util_allocator.cuh>

#include "drift/detail/buffer_policy.hpp"
#include "drift/error.hpp"
#include "drift/detail/histogram.hpp"
#include "drift/detail/no_init.hpp"
#include "drift/detail/select.hpp"

namespace drift {

/// Throws drift::Error (exit code 3) naming the call when a CUDA runtime call fails.
inline void cuda_check(cudaError_t e, const char* what) {
  if (e != cudaSuccess) throw Error(std::string("CUDA error in ") + what + ": " + cudaGetErrorString(e), 3);
}

namespace cuda_detail {

constexpr int kHistThreads = 256;
/// Shared memory the histogram kernels may use per block (the default limit).
constexpr int kHistSharedBytes = 48 * 1024;
/// Bins a privatized block histogram holds (32-bit shared counters).
constexpr int kPrivatizedMaxBins = kHistSharedBytes / 4;
/// The reduction method's table: kReductionThreads columns x kReductionChunk bins (32-bit).
constexpr int kReductionThreads = 128;
constexpr int kReductionChunk = kHistSharedBytes / (4 * kReductionThreads);

/// Per-block counts in shared memory (shared-memory atomics), merged into the global
/// counts with one atomic per non-zero bin and block. Grid-stride over the particles.
template <class Bins>
__global__ void privatized_histogram(std::size_t n, Bins bins, int nbins, unsigned long long* counts) {
  extern __shared__ unsigned int block_counts[];
  for (int b = threadIdx.x; b < nbins; b += blockDim.x) block_counts[b] = 0;
  __syncthreads();
  for (std::size_t i = std::size_t(blockIdx.x) * blockDim.x + threadIdx.x; i < n;
       i += std::size_t(gridDim.x) * blockDim.x)
    bins(i, [](int b) { atomicAdd(block_counts + b, 1u); });
  __syncthreads();
  for (int b = threadIdx.x; b < nbins; b += blockDim.x)
    if (block_counts[b]) atomicAdd(counts + b, (unsigned long long)block_counts[b]);
}

/// The paper's reduction (§5.2): a (bin x thread) table in shared memory, each thread
/// counting its particles in its own column (no atomics), then each bin's row summed by
/// a warp; the block's totals go to its row of `partial` (blocks x nbins). Bins beyond
/// one table are done in chunks, each a further pass over the block's particles.
template <class Bins>
__global__ void reduction_histogram(std::size_t n, Bins bins, int nbins, unsigned long long* partial) {
  __shared__ unsigned int table[kReductionChunk][kReductionThreads];
  const int lane = threadIdx.x & 31, warp = threadIdx.x >> 5, warps = kReductionThreads / 32;
  for (int b0 = 0; b0 < nbins; b0 += kReductionChunk) {
    const int chunk = nbins - b0 < kReductionChunk ? nbins - b0 : kReductionChunk;
    for (int k = 0; k < chunk; ++k) table[k][threadIdx.x] = 0;
    for (std::size_t i = std::size_t(blockIdx.x) * blockDim.x + threadIdx.x; i < n;
         i += std::size_t(gridDim.x) * blockDim.x) {
      const int t = threadIdx.x;
      bins(i, [b0, chunk, t](int b) {
        if (b >= b0 && b < b0 + chunk) ++table[b - b0][t];
      });
    }
    __syncthreads();
    for (int k = warp; k < chunk; k += warps) {
      unsigned long long s = 0;
      for (int t = lane; t < kReductionThreads; t += 32) s += table[k][t];
      for (int off = 16; off > 0; off >>= 1) s += __shfl_down_sync(0xffffffffu, s, off);
      if (lane == 0) partial[std::size_t(blockIdx.x) * nbins + b0 + k] = s;
    }
    __syncthreads();
  }
}

/// counts[b] = sum over blocks of partial[block][b].
__global__ inline void sum_block_rows(const unsigned long long* partial, int blocks, int nbins,
                                      unsigned long long* counts) {
  const int b = blockIdx.x * blockDim.x + threadIdx.x;
  if (b >= nbins) return;
  unsigned long long s = 0;
  for (int k = 0; k < blocks; ++k) s += partial[std::size_t(k) * nbins + b];
  counts[b] = s;
}

/// The current device's multiprocessors (80 where the runtime cannot say), asked once.
inline int multiprocessors() {
  static int sms = [] {
    int dev = 0, v = 0;
    if (cudaGetDevice(&dev) != cudaSuccess ||
        cudaDeviceGetAttribute(&v, cudaDevAttrMultiProcessorCount, dev) != cudaSuccess)
      return 80;
    return v;
  }();
  return sms;
}

/// Blocks for a grid-stride kernel: enough to fill the device a few times over.
inline int grid_blocks(std::size_t n, int threads, int per_sm) {
  const std::size_t need = (n + threads - 1) / threads;
  const std::size_t cap = std::size_t(multiprocessors()) * per_sm;
  return int(need < 1 ? 1 : (need < cap ? need : cap));
}

constexpr int kCountThreads = 256;
/// Runs of slots a block takes at the least, when it takes more than one (H100: 2 runs
/// gain nothing over one on a grid's advance, 4 gain 1-7 %, 16 gain 6-12 %).
constexpr int kMinSlotRuns = 4;

/// The blocks a functor asks to fit on one multiprocessor (AdvanceKernel::min_blocks_per_sm);
/// 1 for those that do not say.
template <class F, class = void>
struct min_blocks_of : std::integral_constant<int, 1> {};
template <class F>
struct min_blocks_of<F, std::void_t<decltype(F::min_blocks_per_sm)>>
    : std::integral_constant<int, F::min_blocks_per_sm> {};
/// The most runs of kCountThreads slots a functor asks each block to take
/// (AdvanceKernel::slot_runs; a functor that asks for more than 1 says in `runs_allowed`
/// how many it may take at run time); 1 for those that do not say.
template <class F, class = void>
struct slot_runs_of : std::integral_constant<int, 1> {};
template <class F>
struct slot_runs_of<F, std::void_t<decltype(F::slot_runs)>> : std::integral_constant<int, F::slot_runs> {};

/// One thread per index: f(i) returns a destination (>= 0) to select i, or -1. Each warp
/// that selects any places its selections with one atomic on *total (a ballot gives each
/// lane its place within the warp, so no barrier stops the block), and writes each as
/// (destination << shift | slot(i)) while there is room (`cap` in all); *total counts them
/// all. A selection with no room for keys (cap 0: a count, such as a relabelling, where
/// most indices may be selected) counts per block, with one barrier and one atomic.
/// (A macro, not a function: the kernels below pass f on as their parameter, which a
/// function would take the address of or copy.)
#define DRIFT_TRANSFORM_SELECT_BODY(done)                                                                \
  const int d = i < n ? f(i) : -1;                                                                       \
  if (cap == 0) { /* the same for the whole launch */                                                    \
    const int count = __syncthreads_count(d >= 0);                                                       \
    if (threadIdx.x == 0 && count) atomicAdd(total, (unsigned long long)count);                          \
    done;                                                                                                \
  }                                                                                                      \
  const unsigned mask = __ballot_sync(0xffffffffu, d >= 0);                                              \
  if (!mask) done; /* the same answer for the whole warp */                                              \
  const unsigned lane = threadIdx.x % 32;                                                                \
  const unsigned leader = unsigned(__ffs(int(mask))) - 1;                                                \
  unsigned long long base = 0;                                                                           \
  if (lane == leader) base = atomicAdd(total, (unsigned long long)__popc(mask));                         \
  base = __shfl_sync(0xffffffffu, base, int(leader));                                                    \
  const unsigned long long pos = base + unsigned(__popc(mask & ((1u << lane) - 1u)));                    \
  if (d >= 0 && pos < cap) keys[pos] = (std::uint64_t(d) << shift) | std::uint64_t(slot(i));

template <class F, class Slot>
__global__ void __launch_bounds__(kCountThreads)
    transform_select_kernel(std::size_t n, F f, Slot slot, std::uint64_t* keys, std::size_t cap,
                            unsigned long long* total, int shift) {
  const std::size_t i = std::size_t(blockIdx.x) * kCountThreads + threadIdx.x;
  DRIFT_TRANSFORM_SELECT_BODY(return)
}
/// The same for a functor that asks for MinBlocks blocks a multiprocessor: launch bounds
/// that cap its registers. (Only there: a minimum of 1 block, which says nothing, still
/// lets ptxas take more registers than the plain bound, 48 -> 62 for the rotation field.)
template <class F, class Slot, int MinBlocks>
__global__ void __launch_bounds__(kCountThreads, MinBlocks)
    transform_select_kernel_bounded(std::size_t n, F f, Slot slot, std::uint64_t* keys, std::size_t cap,
                                    unsigned long long* total, int shift) {
  const std::size_t i = std::size_t(blockIdx.x) * kCountThreads + threadIdx.x;
  DRIFT_TRANSFORM_SELECT_BODY(return)
}
/// The same for a functor that asks for runs of slots (AdvanceKernel::slot_runs): each
/// block takes `runs` runs of kCountThreads consecutive slots in turn, so that the slots of
/// a block, near each other in the cell order, find in L1 the grid nodes its earlier runs
/// loaded. With the plain bound, and (_bounded) with MinBlocks.
#define DRIFT_TRANSFORM_SELECT_RUNS                                                                    \
  const std::size_t first = std::size_t(blockIdx.x) * std::size_t(runs) * kCountThreads + threadIdx.x;   \
  for (int r = 0; r < runs; ++r) {                                                                       \
    const std::size_t i = first + std::size_t(r) * kCountThreads;                                        \
    DRIFT_TRANSFORM_SELECT_BODY(continue)                                                                \
  }
template <class F, class Slot>
__global__ void __launch_bounds__(kCountThreads)
    transform_select_kernel_runs(std::size_t n, F f, Slot slot, std::uint64_t* keys, std::size_t cap,
                                 unsigned long long* total, int shift, int runs) {
  DRIFT_TRANSFORM_SELECT_RUNS
}
template <class F, class Slot, int MinBlocks>
__global__ void __launch_bounds__(kCountThreads, MinBlocks)
    transform_select_kernel_runs_bounded(std::size_t n, F f, Slot slot, std::uint64_t* keys, std::size_t cap,
                                         unsigned long long* total, int shift, int runs) {
  DRIFT_TRANSFORM_SELECT_RUNS
}
#undef DRIFT_TRANSFORM_SELECT_RUNS
#undef DRIFT_TRANSFORM_SELECT_BODY

/// Scratch memory for Thrust's algorithms from CUB's caching allocator: a step calls a
/// dozen algorithms, each of which would otherwise cudaMalloc and cudaFree its
/// temporary storage. Blocks are binned by powers of two from 1 KiB to 2 GiB (CUB's bin sizes are 32-bit),
/// larger ones are allocated as asked and freed at once; at most 4 GiB stay cached. Never destroyed: freeing
/// after the CUDA runtime has shut down at exit would fail, and the process's memory goes with it anyway.
struct ScratchAllocator {
  using value_type = char;
  static cub::CachingDeviceAllocator& cache() {
    static auto* c = new cub::CachingDeviceAllocator(2, 10, 31, std::size_t(4) << 30, true);
    return *c;
  }
  char* allocate(std::ptrdiff_t n) {
    void* p = nullptr;
    cuda_check(cache().DeviceAllocate(&p, std::size_t(n)), "device scratch allocation");
    return static_cast<char*>(p);
  }
  void deallocate(char* p, std::size_t) { cache().DeviceFree(p); }
};

}  // namespace cuda_detail

struct CudaBackend {
  static constexpr const char* name = "cuda";
  static cuda_detail::ScratchAllocator& scratch() {
    static cuda_detail::ScratchAllocator alloc;
    return alloc;
  }
  template <class T>
  using vector = thrust::cuda::vector<T>;
  /// A vector whose new elements are left unset (NoInit): for buffers written before read.
  template <class T>
  using buffer = thrust::cuda::vector<T, NoInit<thrust::cuda::allocator<T>>>;
  /// Thrust's CUDA system with cached scratch memory (cuda_detail::ScratchAllocator).
  static auto policy() { return thrust::cuda::par(scratch()); }
  /// policy() without the wait at the end of each algorithm: for a kernel whose results a
  /// copy that follows on the same (default) stream reads.
  static auto policy_nosync() { return thrust::cuda::par_nosync(scratch()); }
  static constexpr bool memory_is_host = false;

  /// The counts of a selection's two parts (select_begin .. selected), in device memory.
  static unsigned long long* select_total() {
    static unsigned long long* total = [] {
      unsigned long long* p = nullptr;
      cuda_check(cudaMalloc(&p, 2 * sizeof(unsigned long long)), "cudaMalloc (counter)");
      return p;
    }();
    return total;
  }

  /// A point in the work queued so far (a CUDA event on the default stream): wait() blocks
  /// the host until the work before the last record() has finished, and not for what was
  /// queued after it.
  class Marker {
   public:
    Marker() = default;
    Marker(const Marker&) = delete;
    Marker& operator=(const Marker&) = delete;
    ~Marker() {
      if (ev_) cudaEventDestroy(ev_);
    }
    void record() { record_on(0); }
    /// The same on the pack stream.
    void record_after_pack() { record_on(pack_stream()); }
    void wait() {
      if (ev_) cuda_check(cudaEventSynchronize(ev_), "cudaEventSynchronize");
    }

   private:
    void record_on(cudaStream_t stream) {
      if (!ev_) cuda_check(cudaEventCreateWithFlags(&ev_, cudaEventDisableTiming), "cudaEventCreate");
      cuda_check(cudaEventRecord(ev_, stream), "cudaEventRecord");
    }
    cudaEvent_t ev_ = nullptr;
  };

  /// The copies of an exchange run on a stream of their own (non-blocking: beside the
  /// kernels of the default stream, such as the advance that an exchange completes behind).
  static cudaStream_t copy_stream() {
    static cudaStream_t s = [] {
      cudaStream_t c = nullptr;
      cuda_check(cudaStreamCreateWithFlags(&c, cudaStreamNonBlocking), "cudaStreamCreate (copies)");
      return c;
    }();
    return s;
  }
  /// Queues a copy (host or device memory, either way) on the copy stream.
  static void copy_beside(void* dst, const void* src, std::size_t bytes) {
    if (bytes) cuda_check(cudaMemcpyAsync(dst, src, bytes, cudaMemcpyDefault, copy_stream()), "cudaMemcpyAsync");
  }
  /// Blocks the host until the copy stream's copies have finished.
  static void wait_beside() { cuda_check(cudaStreamSynchronize(copy_stream()), "copies"); }
  /// The exchange's packing (the keys' sort, the gather, the owners' counts to the host)
  /// runs on a stream of its own, non-blocking and of the highest priority: beside the
  /// next advance, whose blocks wait while the packing's are scheduled.
  static cudaStream_t pack_stream() {
    static cudaStream_t s = [] {
      int least = 0, greatest = 0;
      cuda_check(cudaDeviceGetStreamPriorityRange(&least, &greatest), "cudaDeviceGetStreamPriorityRange");
      cudaStream_t c = nullptr;
      cuda_check(cudaStreamCreateWithPriority(&c, cudaStreamNonBlocking, greatest), "cudaStreamCreate (pack)");
      return c;
    }();
    return s;
  }
  /// Thrust on the pack stream, not waited for.
  static auto pack_policy() { return thrust::cuda::par_nosync(scratch()).on(pack_stream()); }
  /// The pack stream's work from now on waits for what the default stream queued so far.
  static void pack_after_main() { stream_waits(pack_stream(), 0); }
  /// The default stream's work from now on waits for what the pack stream queued so far.
  static void main_after_pack() { stream_waits(0, pack_stream()); }
  /// `waiter` waits (on the device) for what `first` queued so far. One event serves every
  /// call: a wait takes the event as its last record left it.
  static void stream_waits(cudaStream_t waiter, cudaStream_t first) {
    static cudaEvent_t ev = [] {
      cudaEvent_t e = nullptr;
      cuda_check(cudaEventCreateWithFlags(&e, cudaEventDisableTiming), "cudaEventCreate");
      return e;
    }();
    cuda_check(cudaEventRecord(ev, first), "cudaEventRecord");
    cuda_check(cudaStreamWaitEvent(waiter, ev, 0), "cudaStreamWaitEvent");
  }
  /// Makes what the default stream queues from now on wait for the copy stream's copies.
  static void after_beside() { stream_waits(0, copy_stream()); }

  /// Pinned (page-locked) host staging buffer for MPI: one D->H and one H->D copy per exchange.
  class HostBuffer {
   public:
    HostBuffer() = default;
    HostBuffer(const HostBuffer&) = delete;
    HostBuffer& operator=(const HostBuffer&) = delete;
    ~HostBuffer() {
      if (ptr_) cudaFreeHost(ptr_);
    }
    /// Room for `bytes`; a buffer too small or oversized (buffer_policy.hpp) is replaced.
    void* reserve(std::size_t bytes) {
      if (bytes > cap_ || buffer_oversized(cap_, bytes)) {
        if (ptr_) cuda_check(cudaFreeHost(ptr_), "cudaFreeHost");
        ptr_ = nullptr;
        cap_ = 0;
        const std::size_t want = bytes + bytes / 2;
        cuda_check(cudaMallocHost(&ptr_, want), "cudaMallocHost (MPI staging buffer)");
        cap_ = want;
      }
      return ptr_;
    }
    std::size_t bytes() const { return cap_; }

   private:
    void* ptr_ = nullptr;
    std::size_t cap_ = 0;
  };

  /// Device memory shared with the other processes of a node (CUDA IPC), for NodePeers.
  /// Failures to export or map return false or null (and clear CUDA's error state) so
  /// the caller can fall back to MPI.
  struct PeerMemory {
    using Handle = cudaIpcMemHandle_t;
    using Mapping = void*;  ///< the peer's allocation in this process's address space
    /// `base` must be the start of a cudaMalloc allocation (a vector's data).
    static bool export_handle(const void* base, Handle* h) {
      if (cudaIpcGetMemHandle(h, const_cast<void*>(base)) == cudaSuccess) return true;
      (void)cudaGetLastError();
      return false;
    }
    static bool open(const Handle& h, Mapping* m) {
      if (cudaIpcOpenMemHandle(m, h, cudaIpcMemLazyEnablePeerAccess) == cudaSuccess) return true;
      (void)cudaGetLastError();
      return false;
    }
    static void close(const Mapping& m) { (void)cudaIpcCloseMemHandle(m); }
    /// On the copy stream: the default stream's unpack waits for it (after_beside).
    static void copy_async(void* dst, const Mapping& m, std::size_t offset, std::size_t bytes) {
      if (bytes)
        cuda_check(cudaMemcpyAsync(dst, static_cast<const char*>(m) + offset, bytes, cudaMemcpyDefault,
                                   copy_stream()),
                   "cudaMemcpyAsync (node peer)");
    }
    /// The mapping is device memory of this process's address space: kernels read it there.
    static const void* view(const Mapping& m, std::size_t offset, std::size_t, std::vector<unsigned char>&) {
      return static_cast<const char*>(m) + offset;
    }
    static void wait() { cuda_check(cudaStreamSynchronize(copy_stream()), "node peer copies"); }
  };

  static void copy_to_host(void* dst, const void* src, std::size_t bytes) {
    if (bytes) cuda_check(cudaMemcpy(dst, src, bytes, cudaMemcpyDeviceToHost), "cudaMemcpy D->H");
  }
  static void copy_to_device(void* dst, const void* src, std::size_t bytes) {
    if (bytes) cuda_check(cudaMemcpy(dst, src, bytes, cudaMemcpyHostToDevice), "cudaMemcpy H->D");
  }
  /// The device of the calling thread (a host thread of its own starts on device 0).
  static int current_device() {
    int d = 0;
    cuda_check(cudaGetDevice(&d), "cudaGetDevice");
    return d;
  }
  /// Makes a host thread of the caller's own use `device` (current_device() of the caller).
  static void use_device(int device) { cuda_check(cudaSetDevice(device), "cudaSetDevice (a frame read ahead)"); }
  /// Copies host memory to device memory from such a thread, on a stream of the thread's
  /// own (non-blocking: beside the kernels of the default stream, which never wait for
  /// it), once the work before `after` has finished; returns when the copy has arrived.
  /// The frames read ahead (grid_engine.hpp) arrive so while the steps run.
  template <class M>
  static void upload_from_thread(void* dst, const void* src, std::size_t bytes, M& after) {
    after.wait();
    if (!bytes) return;
    cudaStream_t s = nullptr;
    cuda_check(cudaStreamCreateWithFlags(&s, cudaStreamNonBlocking), "cudaStreamCreate (a frame read ahead)");
    cudaError_t e = cudaMemcpyAsync(dst, src, bytes, cudaMemcpyHostToDevice, s);
    if (e == cudaSuccess) e = cudaStreamSynchronize(s);
    cudaStreamDestroy(s);
    cuda_check(e, "cudaMemcpyAsync H->D (a frame read ahead)");
  }
  /// Copies within device memory.
  static void copy_within(void* dst, const void* src, std::size_t bytes) {
    if (bytes) cuda_check(cudaMemcpy(dst, src, bytes, cudaMemcpyDeviceToDevice), "cudaMemcpy D->D");
  }
  /// Device memory still free.
  static std::size_t available_bytes() {
    std::size_t free = 0, total = 0;
    cuda_check(cudaMemGetInfo(&free, &total), "cudaMemGetInfo");
    return free;
  }
  /// Queues a copy from the device to pinned host memory on the pack stream (a Marker
  /// recorded after it there says when it has arrived).
  static void copy_to_host_async(void* dst, const void* src, std::size_t bytes) {
    if (bytes)
      cuda_check(cudaMemcpyAsync(dst, src, bytes, cudaMemcpyDeviceToHost, pack_stream()), "cudaMemcpyAsync D->H");
  }
  /// Counts the bin map over particles [0, n) into device counts[0, nbins) (overwritten).
  /// privatized: shared-memory block histograms (global atomics past kPrivatizedMaxBins);
  /// reduction: the paper's per-block table and a second pass over the block rows;
  /// atomic: one global atomic per count.
  template <class Bins>
  static void histogram(std::size_t n, const Bins& bins, int nbins, HistogramMethod m,
                        unsigned long long* counts) {
    using namespace cuda_detail;
    if (m == HistogramMethod::reduction && n > 0) {
      const int blocks = grid_blocks(n, kReductionThreads, 8);
      thrust::cuda::vector<unsigned long long> partial(std::size_t(blocks) * nbins);
      reduction_histogram<<<blocks, kReductionThreads>>>(n, bins, nbins,
                                                         thrust::raw_pointer_cast(partial.data()));
      sum_block_rows<<<(nbins + 255) / 256, 256>>>(thrust::raw_pointer_cast(partial.data()), blocks, nbins,
                                                   counts);
      cuda_check(cudaDeviceSynchronize(), "reduction histogram");
      return;
    }
    cuda_check(cudaMemset(counts, 0, std::size_t(nbins) * sizeof(unsigned long long)), "cudaMemset");
    if (n == 0) return;
    if (m == HistogramMethod::privatized && nbins <= kPrivatizedMaxBins) {
      privatized_histogram<<<grid_blocks(n, kHistThreads, 8), kHistThreads, std::size_t(nbins) * 4>>>(
          n, bins, nbins, counts);
      cuda_check(cudaDeviceSynchronize(), "privatized histogram");
      return;
    }
    thrust::for_each(policy(), thrust::counting_iterator<std::size_t>(0),
                     thrust::counting_iterator<std::size_t>(n), AtomicHistogramKernel<Bins>{bins, counts});
  }

  /// Runs f(i) for every i in [0, n); f returns a destination (>= 0) to select i, or -1.
  /// Returns how many were selected and writes the first `cap` of them to `keys` as
  /// (destination << shift | i) (i < 2^shift, shift <= 32), in slot order only within
  /// blocks (select_ordered_bits; keys may be null when cap is 0): one thread per index, so a heavy
  /// f (the advance) keeps its registers and occupancy.
  template <class F>
  static std::size_t transform_select(std::size_t n, const F& f, std::uint64_t* keys, std::size_t cap,
                                      int shift = 32) {
    select_begin();
    select(n, f, keys, cap, shift);
    return selected();
  }
  /// transform_select in launches (select.hpp), none of which waits for the device:
  /// select_begin() starts a selection of two parts, each select() queues a launch whose
  /// keys (destination << shift | slot(i)) go to part `part` after that part's earlier
  /// launches' (`cap` in all), and selected() waits for all that was queued before it and
  /// returns part 0's count (and part 1's in *other).
  static void select_begin() {
    cuda_check(cudaMemsetAsync(select_total(), 0, 2 * sizeof(unsigned long long)), "cudaMemsetAsync");
  }
  template <class F, class Slot = SlotIsIndex>
  static void select(std::size_t n, const F& f, std::uint64_t* keys, std::size_t cap, int shift,
                     Slot slot = {}, int part = 0) {
    using namespace cuda_detail;
    if (!n) return;
    const std::size_t blocks = (n + kCountThreads - 1) / kCountThreads;
    constexpr int min_blocks = min_blocks_of<F>::value;
    constexpr int max_runs = slot_runs_of<F>::value;
    int runs = 1;
    if constexpr (max_runs > 1) {
      // As many runs a block as it may take (runs_allowed) and leave 16 blocks a
      // multiprocessor (4 waves of 4); fewer than kMinSlotRuns gain less than the runs'
      // loop costs, so those launches take one run a block.
      const std::size_t fill = std::size_t(multiprocessors()) * 16;
      runs = int(std::min<std::size_t>(blocks / fill, std::size_t(std::min(max_runs, f.runs_allowed))));
      if (runs >= kMinSlotRuns) {
        const std::size_t run = std::size_t(kCountThreads) * std::size_t(runs);
        const unsigned launched = unsigned((n + run - 1) / run);
        if constexpr (min_blocks > 1)
          transform_select_kernel_runs_bounded<F, Slot, min_blocks>
              <<<launched, kCountThreads>>>(n, f, slot, keys, cap, select_total() + part, shift, runs);
        else
          transform_select_kernel_runs<<<launched, kCountThreads>>>(n, f, slot, keys, cap,
                                                                    select_total() + part, shift, runs);
      }
    }
    if (runs < kMinSlotRuns) {
      if constexpr (min_blocks > 1)
        transform_select_kernel_bounded<F, Slot, min_blocks>
            <<<unsigned(blocks), kCountThreads>>>(n, f, slot, keys, cap, select_total() + part, shift);
      else
        transform_select_kernel<<<unsigned(blocks), kCountThreads>>>(n, f, slot, keys, cap,
                                                                      select_total() + part, shift);
    }
    cuda_check(cudaGetLastError(), "advance kernel launch");
  }
  static std::size_t selected(std::size_t* other = nullptr) {
    unsigned long long host[2] = {0, 0};
    cuda_check(cudaMemcpy(host, select_total(), sizeof host, cudaMemcpyDeviceToHost), "advance kernel");
    if (other) *other = std::size_t(host[1]);
    return std::size_t(host[0]);
  }
  /// A launch's keys come in slot order within each warp of 2^5 = 32 indices (a ballot),
  /// and the warps in no particular order (each places its keys by an atomic), so sorting
  /// the keys of a launch over the slots needs none of the slot's lowest 5 bits. (With 1 %
  /// leaving, the advance is 1.06-1.09 x slower than with none on an H100; placing them per
  /// block of 256 by a block scan, which ordered 8 bits, made it 1.12-1.16 x, and ordering
  /// the blocks too by CUB's decoupled look-back 2.1 x on an H200: docs/history/benchmarks-2026-12.md.)
  static constexpr int select_ordered_bits = 5;
  static_assert((1 << select_ordered_bits) == 32);

  /// Sorts keys[0, n) stably by their bits [begin_bit, end_bit) (the bits from end_bit up
  /// must be zero) with CUB's radix sort, one pass per 8 bits rather than 8 for a whole
  /// 64-bit key; `alt` is room for n more. Returns where the sorted keys are: `keys` or
  /// `alt`. On the pack stream, not waited for.
  static const std::uint64_t* sort_keys(std::uint64_t* keys, std::uint64_t* alt, std::size_t n, int begin_bit,
                                        int end_bit) {
    cub::DoubleBuffer<std::uint64_t> buf(keys, alt);
    const auto num = static_cast<std::int64_t>(n);
    with_scratch(
        "cub::DeviceRadixSort",
        [&](void* tmp, std::size_t& bytes) {
          return cub::DeviceRadixSort::SortKeys(tmp, bytes, buf, num, begin_bit, end_bit, pack_stream());
        },
        pack_stream());
    return buf.Current();
  }

  /// Sorts the pairs (keys[i], vals[i]), i < n, by the keys' bits [0, end_bit) (the rest
  /// must be zero) with CUB's radix sort, which is stable: one pass per 8 bits, so one for
  /// the owners of up to 256 ranks where a whole 32-bit key takes four. `keys_alt` and
  /// `vals_alt` are room for n more. Returns whether the sorted pairs are in the alt arrays.
  static bool sort_pairs(std::uint32_t* keys, std::uint32_t* keys_alt, std::uint32_t* vals,
                         std::uint32_t* vals_alt, std::size_t n, int end_bit) {
    cub::DoubleBuffer<std::uint32_t> k(keys, keys_alt), v(vals, vals_alt);
    const auto num = static_cast<std::int64_t>(n);
    with_scratch("cub::DeviceRadixSort", [&](void* tmp, std::size_t& bytes) {
      return cub::DeviceRadixSort::SortPairs(tmp, bytes, k, v, num, 0, end_bit);
    });
    return k.Current() != keys;
  }

  /// Runs a CUB device algorithm `run(temp, bytes)` on `stream` twice, as CUB asks: once
  /// with no temporary storage to learn its size, then with that much from the scratch
  /// cache. The scratch goes back at once, tied to the stream: whoever reuses it on that
  /// stream runs after `run`, and on another only once `run` is done (CUB's allocator
  /// waits for the stream's event).
  template <class Run>
  static void with_scratch(const char* what, Run run, cudaStream_t stream = 0) {
    std::size_t bytes = 0;
    cuda_check(run(nullptr, bytes), what);
    void* tmp = nullptr;
    cuda_check(cuda_detail::ScratchAllocator::cache().DeviceAllocate(&tmp, bytes, stream), "device scratch allocation");
    const cudaError_t e = run(tmp, bytes);
    cuda_detail::ScratchAllocator::cache().DeviceFree(tmp);
    cuda_check(e, what);
  }

  /// CUB's DeviceHistogram::HistogramEven: `cells` equal cells over [lo, hi) (bench reference).
  static constexpr bool has_library_histogram = true;
  static void library_histogram(const double* v, std::size_t n, double lo, double hi, int cells,
                                unsigned long long* counts) {
    std::size_t bytes = 0;
    const auto num = static_cast<long long>(n);
    cuda_check(cub::DeviceHistogram::HistogramEven(nullptr, bytes, v, counts, cells + 1, lo, hi, num),
               "cub::DeviceHistogram::HistogramEven");
    thrust::cuda::vector<char> scratch(bytes);
    cuda_check(cub::DeviceHistogram::HistogramEven(thrust::raw_pointer_cast(scratch.data()), bytes, v, counts,
                                                   cells + 1, lo, hi, num),
               "cub::DeviceHistogram::HistogramEven");
  }
  static void synchronize() { cuda_check(cudaDeviceSynchronize(), "cudaDeviceSynchronize"); }

  static std::string device_name() {
    int dev = 0;
    cudaDeviceProp prop{};
    if (cudaGetDevice(&dev) != cudaSuccess || cudaGetDeviceProperties(&prop, dev) != cudaSuccess)
      return "unknown CUDA device";
    return prop.name;
  }
  static std::size_t free_memory() {
    std::size_t free = 0, total = 0;
    if (cudaMemGetInfo(&free, &total) != cudaSuccess) return 0;
    return free;
  }
};

}  // namespace drift
