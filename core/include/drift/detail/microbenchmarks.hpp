// The micro-benchmarks declared in benchmarks.hpp (histogram methods, copy bandwidth),
// written once for both backends and instantiated in omp_engine.cpp and cuda_engine.cu.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <functional>
#include <limits>
#include <vector>

#include <thrust/copy.h>
#include <thrust/for_each.h>
#include <thrust/iterator/counting_iterator.h>
#include <thrust/tabulate.h>

#include "drift/detail/benchmarks.hpp"
#include "drift/detail/histogram.hpp"
#include "drift/initial.hpp"

namespace drift {

namespace detail {
struct UniformSample {
  DRIFT_INLINE double operator()(std::size_t i) const { return uniform01(0x5eedULL, i, 0); }
};
}  // namespace detail

template <class Backend>
std::vector<HistogramTiming> histogram_bench(std::size_t n, int cells, int reps) {
  typename Backend::template vector<double> v(n);
  typename Backend::template vector<unsigned long long> counts(static_cast<std::size_t>(cells));
  thrust::tabulate(Backend::policy(), v.begin(), v.end(), detail::UniformSample{});
  const UniformBins bins{thrust::raw_pointer_cast(v.data()), 0.0, 1.0, cells};
  unsigned long long* c = thrust::raw_pointer_cast(counts.data());

  struct Method {
    const char* name;
    std::function<void()> run;
  };
  std::vector<Method> methods = {
      {"privatized", [&] { Backend::histogram(n, bins, cells, HistogramMethod::privatized, c); }},
      {"atomic", [&] { Backend::histogram(n, bins, cells, HistogramMethod::atomic, c); }},
      {"reduction", [&] { Backend::histogram(n, bins, cells, HistogramMethod::reduction, c); }},
  };
  if constexpr (Backend::has_library_histogram)
    methods.push_back(
        {"cub",
         [&] { Backend::library_histogram(thrust::raw_pointer_cast(v.data()), n, 0.0, 1.0, cells, c); }});

  std::vector<HistogramTiming> out;
  std::vector<unsigned long long> first, now(static_cast<std::size_t>(cells));
  for (const auto& m : methods) {
    double best = std::numeric_limits<double>::infinity();
    for (int r = -1; r < reps; ++r) {  // r = -1: warm-up
      Backend::synchronize();
      const auto t0 = std::chrono::steady_clock::now();
      m.run();
      Backend::synchronize();
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (r >= 0) best = std::min(best, s);
    }
    Backend::copy_to_host(now.data(), c, now.size() * sizeof(unsigned long long));
    if (first.empty()) first = now;
    std::uint64_t total = 0;
    for (auto k : now) total += k;
    out.push_back({m.name, best, total, now == first});
  }
  return out;
}

/// The copy roof: bytes read and written per second by the best of `reps` passes over
/// `bytes` of doubles. On the device Thrust's copy; on the host a STREAM-style update in
/// place, one vectorised loop over each thread's static share (Thrust's OpenMP copy went
/// through an iterator adaptor that the compiler did not vectorise).
template <class Backend>
double copy_bandwidth_bench(std::size_t bytes, int reps) {
  const std::size_t n = bytes / sizeof(double);
  // Filled in parallel (first touch); the host updates a in place and needs no b.
  typename Backend::template vector<double> a(n, 1.0), b(Backend::memory_is_host ? 0 : n);
  double best = std::numeric_limits<double>::infinity();
  for (int r = -1; r < reps; ++r) {
    Backend::synchronize();
    const auto t0 = std::chrono::steady_clock::now();
    if constexpr (Backend::memory_is_host) {
      // In place (each element read and written back, as the advance does with x and y):
      // a copy to another array would also read every destination line before writing it
      // (write-allocate), traffic that neither the copy's count nor the advance's has.
      double* pa = thrust::raw_pointer_cast(a.data());
      const std::int64_t nn = std::int64_t(n);
#pragma omp parallel for simd schedule(static)
      for (std::int64_t i = 0; i < nn; ++i) pa[i] = pa[i] * 0.5 + 0.5;
    } else {
      thrust::copy(Backend::policy(), a.begin(), a.end(), b.begin());
    }
    Backend::synchronize();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (r >= 0) best = std::min(best, s);
  }
  return 2.0 * double(n * sizeof(double)) / best;
}

namespace detail {
template <class Real>
struct SincospiKernel {
  const Real* x;
  Real *s, *c;
  bool up_to_sign;
  DRIFT_INLINE void operator()(std::size_t i) const {
    if (up_to_sign)
      sincospi_up_to_sign(x[i], s + i, c + i);
    else
      sincospi(x[i], s + i, c + i);
  }
};
}  // namespace detail

namespace detail {
/// Selects about one index in `every` (benchmarks.hpp: backend_transform_select).
struct HashedSelection {
  std::uint32_t every;
  int owners;
  DRIFT_INLINE int operator()(std::size_t i) const {
    const std::uint64_t h = (std::uint64_t(i) + 1) * 0x9E3779B97F4A7C15ull;
    return (h >> 40) % every == 0 ? int((i / 7) % std::size_t(owners)) : -1;
  }
};
}  // namespace detail

/// Backend::transform_select of detail::HashedSelection (benchmarks.hpp:
/// backend_transform_select).
template <class Backend>
std::vector<std::uint64_t> transform_select_on(std::size_t n, std::uint32_t every, int owners, std::size_t cap,
                                               std::size_t* selected) {
  typename Backend::template vector<std::uint64_t> keys(std::max<std::size_t>(cap, 1));
  *selected = Backend::transform_select(n, detail::HashedSelection{every, owners},
                                        cap ? thrust::raw_pointer_cast(keys.data()) : nullptr, cap);
  std::vector<std::uint64_t> out(std::min(cap, *selected));
  thrust::copy(keys.begin(), keys.begin() + std::ptrdiff_t(out.size()), out.begin());
  return out;
}

/// Backend::sort_keys of `keys` (benchmarks.hpp: backend_sort_keys).
template <class Backend>
std::vector<std::uint64_t> sort_keys_on(const std::vector<std::uint64_t>& keys, int begin_bit, int end_bit) {
  typename Backend::template vector<std::uint64_t> d(keys.begin(), keys.end()), alt(std::max<std::size_t>(keys.size(), 1));
  using thrust::raw_pointer_cast;
  const std::uint64_t* sorted = Backend::sort_keys(raw_pointer_cast(d.data()), raw_pointer_cast(alt.data()),
                                                   keys.size(), begin_bit, end_bit);
  Backend::synchronize();
  const auto& result = sorted == raw_pointer_cast(alt.data()) ? alt : d;
  std::vector<std::uint64_t> out(keys.size());
  thrust::copy(result.begin(), result.begin() + std::ptrdiff_t(keys.size()), out.begin());
  return out;
}

/// sincospi or sincospi_up_to_sign of every x on the backend (benchmarks.hpp:
/// backend_sincospi).
template <class Backend, class Real>
void sincospi_on(const std::vector<Real>& x, std::vector<Real>* s, std::vector<Real>* c, Sincospi kind) {
  const typename Backend::template vector<Real> dx(x.begin(), x.end());
  typename Backend::template vector<Real> ds(x.size()), dc(x.size());
  using thrust::raw_pointer_cast;
  const detail::SincospiKernel<Real> k{raw_pointer_cast(dx.data()), raw_pointer_cast(ds.data()),
                                       raw_pointer_cast(dc.data()), kind == Sincospi::up_to_sign};
  thrust::for_each(Backend::policy(), thrust::counting_iterator<std::size_t>(0),
                   thrust::counting_iterator<std::size_t>(x.size()), k);
  s->resize(x.size());
  c->resize(x.size());
  thrust::copy(ds.begin(), ds.end(), s->begin());
  thrust::copy(dc.begin(), dc.end(), c->begin());
}

}  // namespace drift
