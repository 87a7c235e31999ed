// Micro-benchmarks run by `drift bench`: the library's kernels timed on one
// rank's backend, without a scene.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "drift/engine.hpp"

namespace drift {

/// One method of counting particles into cells (paper Fig. 16).
struct HistogramTiming {
  std::string method;     ///< privatized | atomic | reduction | cub (CUDA only: CUB DeviceHistogram)
  double seconds;         ///< fastest of the repetitions, device work complete
  std::uint64_t counted;  ///< particles counted (all of them: the cells cover the range)
  bool agrees;            ///< the counts equal those of the first method, cell by cell
};

/// Counts `n` uniform random coordinates in [0, 1) into `cells` equal cells with every
/// method on the backend, `reps` times each (after one warm-up), on this rank alone.
std::vector<HistogramTiming> benchmark_histogram(BackendKind backend, std::size_t n, int cells, int reps);

/// Device-to-device copy bandwidth of the backend (the memory roof), in bytes/s: the
/// best of `reps` copies of `bytes` bytes, counting each byte read and written.
double benchmark_copy_bandwidth(BackendKind backend, std::size_t bytes, int reps);

/// Which of the kernels' sin(pi x), cos(pi x) (macros.hpp): `sincospi`, or
/// `sincospi_up_to_sign`, the same up to a sign common to both.
enum class Sincospi { exact, up_to_sign };

/// sin(pi x) and cos(pi x) of every x as the backend's kernels compute them, so that tests
/// can check the device's trigonometry against a reference. Real is double or float.
template <class Real>
void backend_sincospi(BackendKind backend, const std::vector<Real>& x, std::vector<Real>* s,
                      std::vector<Real>* c, Sincospi kind = Sincospi::exact);

/// The keys (owner << 32 | i) Backend::transform_select writes when index i of [0, n) is
/// selected for about one in `every` indices (a hash of i decides) with owner (i / 7) %
/// `owners`, with room for `cap` keys; *selected gets how many were selected. Tests check
/// the order and the counts on each backend.
std::vector<std::uint64_t> backend_transform_select(BackendKind backend, std::size_t n, std::uint32_t every,
                                                    int owners, std::size_t cap, std::size_t* selected);

/// `keys` sorted stably by their bits [begin_bit, end_bit) with Backend::sort_keys (the
/// exchange's sort of the leavers' keys; bits from end_bit up must be zero). Tests check
/// the order on each backend.
std::vector<std::uint64_t> backend_sort_keys(BackendKind backend, const std::vector<std::uint64_t>& keys,
                                             int begin_bit, int end_bit);

}  // namespace drift
