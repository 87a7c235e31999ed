// Reproducibility: float64 results bitwise identical between runs and between
// OpenMP thread counts; CUDA and OpenMP agree to a stated tolerance where a GPU is visible.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <tuple>
#include <utility>
#include <vector>

#include "drift/detail/benchmarks.hpp"
#include "drift/error.hpp"
#include "helpers.hpp"

namespace drift::test {
namespace {

/// The CUDA comparisons run where the build has the CUDA backend and a GPU is visible.
bool gpu_visible() {
  return cuda_backend_built() && cuda_device_count() > 0;
}

const char* kVortex = R"(
[particles]
count = 5000
mean = [0.5, 0.7]
sigma = 0.12
[time]
dt = 0.01
steps = 200
)";

TEST(Reproducibility, SameSceneSameBitsAcrossRunsAndThreads) {
  const Scene s = scene(kVortex);
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  const ParticleData one = run_and_gather(s, MPI_COMM_WORLD);
  const ParticleData again = run_and_gather(s, MPI_COMM_WORLD);
  omp_set_num_threads(2);
  const ParticleData two = run_and_gather(s, MPI_COMM_WORLD);
  omp_set_num_threads(threads);
  expect_bitwise_equal(one, again);
  expect_bitwise_equal(one, two);
}

TEST(Reproducibility, Float32RunsAreDeterministicToo) {
  const Scene s = scene(kVortex, {"precision=float32"});
  expect_bitwise_equal(run_and_gather(s, MPI_COMM_WORLD), run_and_gather(s, MPI_COMM_WORLD));
}

TEST(Reproducibility, Float32TracksFloat64) {
  // 200 RK4 steps of the vortex: float32 stays within 1e-4 of float64 (measured 5e-6).
  const ParticleData d = run_and_gather(scene(kVortex), MPI_COMM_WORLD);
  const ParticleData f = run_and_gather(scene(kVortex, {"precision=float32"}), MPI_COMM_WORLD);
  const double err = max_distance(d, f);
  std::printf("float32 vs float64 after 200 vortex steps: %.3e\n", err);
  EXPECT_LT(err, 1e-4);
}

// The trigonometry every kernel uses (sincospi: a polynomial of drift's own on each
// backend) against long double: within 2 ulp where the value is at least 0.01 (near the
// zeros the reference's own argument rounding dominates), and exact at every multiple of 1/2,
// in both precisions, on the CPU and, where a GPU is visible, on it. sincospi_up_to_sign (the
// vortex's) the same after its sign, which must be common to s and c.
template <class Real>
void expect_sincospi_within_two_ulp(BackendKind backend, Sincospi kind) {
  std::mt19937_64 g(3);
  std::uniform_real_distribution<double> u(-8, 8);
  std::vector<Real> x(200000);
  for (Real& v : x) v = Real(u(g));
  for (int k = -8; k <= 8; ++k) x[std::size_t(k + 8)] = Real(0.5) * Real(k);
  std::vector<Real> s, c;
  backend_sincospi(backend, x, &s, &c, kind);
  const long double pi_l = 3.141592653589793238462643383279502884L;
  const int digits = std::numeric_limits<Real>::digits - 1;
  const auto ulps = [&](Real got, long double want) {
    return double(std::fabs((long double)got - want)) / std::ldexp(1.0, std::ilogb(double(want)) - digits);
  };
  double worst = 0;
  std::size_t flipped = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const long double ws = std::sin(pi_l * x[i]), wc = std::cos(pi_l * x[i]);
    // The sign: the larger of |sin| and |cos| (at least 0.7) decides; exact needs +1.
    const long double big = std::fabs(ws) > std::fabs(wc) ? ws : wc;
    const Real got_big = std::fabs(ws) > std::fabs(wc) ? s[i] : c[i];
    const int sign = (got_big < 0) == (big < 0) ? 1 : -1;
    if (kind == Sincospi::exact) {
      ASSERT_EQ(sign, 1) << x[i];
    }
    flipped += sign < 0;
    if (std::fabs(double(ws)) > 0.01) worst = std::max(worst, ulps(sign * s[i], ws));
    if (std::fabs(double(wc)) > 0.01) worst = std::max(worst, ulps(sign * c[i], wc));
  }
  EXPECT_LE(worst, 2.0);
  if (kind == Sincospi::up_to_sign) {
    EXPECT_GT(flipped, x.size() / 4);  // it does drop the sign
  }
  for (int k = -8; k <= 8; ++k) {
    const std::size_t i = std::size_t(k + 8);
    const int m = ((k % 4) + 4) % 4;
    const Real want_s = k % 2 ? (m == 1 ? Real(1) : Real(-1)) : Real(0);
    const Real want_c = k % 2 ? Real(0) : (m == 0 ? Real(1) : Real(-1));
    if (kind == Sincospi::exact) {
      EXPECT_EQ(s[i], want_s) << k;
      EXPECT_EQ(c[i], want_c) << k;
    } else {
      EXPECT_EQ(std::fabs(s[i]), std::fabs(want_s)) << k;
      EXPECT_EQ(std::fabs(c[i]), std::fabs(want_c)) << k;
    }
  }
  if (world_rank() == 0)
    std::printf("%s %s (%s): within %.2f ulp\n", backend == BackendKind::cuda ? "cuda" : "omp",
                kind == Sincospi::exact ? "sincospi" : "sincospi_up_to_sign",
                sizeof(Real) == 8 ? "float64" : "float32", worst);
}

TEST(Trigonometry, SincospiWithinTwoUlpAndExactAtHalfIntegersOnEveryBackend) {
  for (const Sincospi kind : {Sincospi::exact, Sincospi::up_to_sign}) {
    expect_sincospi_within_two_ulp<double>(BackendKind::omp, kind);
    expect_sincospi_within_two_ulp<float>(BackendKind::omp, kind);
    if (!gpu_visible()) continue;  // the device's own polynomial is checked on the GPU machine
    expect_sincospi_within_two_ulp<double>(BackendKind::cuda, kind);
    expect_sincospi_within_two_ulp<float>(BackendKind::cuda, kind);
  }
}

// What lets the vortex use sincospi_up_to_sign without changing a bit: on each backend it
// gives sincospi's own values, times one sign common to s and c.
template <class Real>
void expect_up_to_sign_is_sincospi_with_a_common_sign(BackendKind backend) {
  std::mt19937_64 g(5);
  std::uniform_real_distribution<double> u(-8, 8);
  std::vector<Real> x(100000);
  for (Real& v : x) v = Real(u(g));
  for (int k = -16; k <= 16; ++k) x[std::size_t(k + 16)] = Real(0.25) * Real(k);
  std::vector<Real> s, c, s2, c2;
  backend_sincospi(backend, x, &s, &c, Sincospi::exact);
  backend_sincospi(backend, x, &s2, &c2, Sincospi::up_to_sign);
  for (std::size_t i = 0; i < x.size(); ++i) {
    const bool same = s2[i] == s[i] && c2[i] == c[i], flipped = s2[i] == -s[i] && c2[i] == -c[i];
    ASSERT_TRUE(same || flipped) << "x = " << x[i] << ": " << s[i] << ", " << c[i] << " against " << s2[i]
                                 << ", " << c2[i];
  }
}

TEST(Trigonometry, UpToSignIsSincospiTimesACommonSignOnEveryBackend) {
  expect_up_to_sign_is_sincospi_with_a_common_sign<double>(BackendKind::omp);
  expect_up_to_sign_is_sincospi_with_a_common_sign<float>(BackendKind::omp);
  if (!gpu_visible()) return;
  expect_up_to_sign_is_sincospi_with_a_common_sign<double>(BackendKind::cuda);
  expect_up_to_sign_is_sincospi_with_a_common_sign<float>(BackendKind::cuda);
}

// The advance's leaver collection: the keys are the selected indices, each with its owner,
// and the count is of all of them; in increasing order within runs of 2^b indices, b the
// backend's select_ordered_bits (OpenMP: the whole launch, whose exchange then sorts by
// owner only; CUDA: each warp of 32, so its exchange's sort skips the slot's lowest 5
// bits), which a stable sort over the bits from b up puts in full order; with less room,
// on OpenMP, the first ones there; and with no room (a count only, which CUDA takes per
// block) the same count. Sizes cover one partial block, thousands of blocks and a
// selection in every index.
TEST(Backends, TransformSelectWritesEverySelectionWithItsOwner) {
  std::vector<BackendKind> backends{BackendKind::omp};
  if (gpu_visible()) backends.push_back(BackendKind::cuda);
  for (const BackendKind b : backends)
    for (const auto& [n, every] : {std::pair<std::size_t, std::uint32_t>{100, 3}, {3000000, 97}, {700000, 1}}) {
      std::vector<std::uint64_t> want;
      for (std::size_t i = 0; i < n; ++i) {
        const std::uint64_t h = (std::uint64_t(i) + 1) * 0x9E3779B97F4A7C15ull;
        if ((h >> 40) % every == 0) want.push_back((std::uint64_t((i / 7) % 5) << 32) | i);
      }
      const bool in_order = b == BackendKind::omp;
      std::size_t selected = 0;
      std::vector<std::uint64_t> keys = backend_transform_select(b, n, every, 5, want.size() + 10, &selected);
      EXPECT_EQ(selected, want.size());
      const int ordered_bits = in_order ? 32 : 5;  // OmpBackend's and CudaBackend's select_ordered_bits
      std::vector<std::uint64_t> by_high = keys, by_all = keys, want_by_all = want;
      std::stable_sort(by_high.begin(), by_high.end(),
                       [&](std::uint64_t a, std::uint64_t c) { return (a >> ordered_bits) < (c >> ordered_bits); });
      std::sort(by_all.begin(), by_all.end());
      std::sort(want_by_all.begin(), want_by_all.end());
      EXPECT_EQ(by_all, want_by_all) << (in_order ? "omp" : "cuda") << ", n = " << n;
      EXPECT_EQ(by_high, want_by_all) << "in order within runs of 2^" << ordered_bits << " indices, n = " << n;
      if (in_order) {
        EXPECT_EQ(keys, want) << "omp: in increasing index, n = " << n;
      }
      const std::vector<std::uint64_t> first = backend_transform_select(b, n, every, 5, want.size() / 3, &selected);
      EXPECT_EQ(selected, want.size()) << "the count is of all of them, room or not";
      ASSERT_EQ(first.size(), want.size() / 3);
      if (in_order) {
        EXPECT_EQ(first, std::vector<std::uint64_t>(want.begin(), want.begin() + std::ptrdiff_t(want.size() / 3)));
      }
      EXPECT_TRUE(backend_transform_select(b, n, every, 5, 0, &selected).empty());
      EXPECT_EQ(selected, want.size()) << "a count with no room for keys, n = " << n;
    }
}

// The exchange's sort of the leavers' keys: stable by the bits [begin, end) on each backend,
// ties in their first order. On OpenMP a range of up to 12 bits (the owners, keys in slot
// order) goes by a counting pass and a wider one by a merge sort: both are covered.
TEST(Backends, SortKeysIsStableOverItsBits) {
  std::vector<BackendKind> backends{BackendKind::omp};
  if (gpu_visible()) backends.push_back(BackendKind::cuda);
  for (const BackendKind b : backends)
    for (const auto& [n, begin, end] : {std::tuple<std::size_t, int, int>{20000, 22, 24}, {100000, 20, 32},
                                        {3, 5, 6}, {0, 8, 10}, {50000, 5, 30}, {70000, 0, 40}}) {
      std::vector<std::uint64_t> keys(n);
      std::uint64_t h = 0x2545F4914F6CDD1Dull;
      for (auto& k : keys) {
        h ^= h << 13;
        h ^= h >> 7;
        h ^= h << 17;
        k = h & ((std::uint64_t(1) << end) - 1);
      }
      std::vector<std::uint64_t> want = keys;
      std::stable_sort(want.begin(), want.end(),
                       [begin = begin](std::uint64_t a, std::uint64_t c) { return (a >> begin) < (c >> begin); });
      EXPECT_EQ(backend_sort_keys(b, keys, begin, end), want)
          << (b == BackendKind::omp ? "omp" : "cuda") << ", n = " << n << ", bits [" << begin << ", " << end << ")";
    }
  try {
    backend_sort_keys(BackendKind::omp, {1, 2}, 10, 5);
    ADD_FAILURE() << "a bit range with begin after end was accepted";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "sort_keys probe: bits must satisfy 0 <= begin_bit <= end_bit <= 64");
    EXPECT_EQ(e.exit_code(), 2);
  }
}

// The same scene on both backends. Not bitwise: nvcc contracts a*b+c into FMAs and
// the device's sincospi polynomial is not the host's. Measured on an H100:
// see docs/history/benchmarks-2026-12.md; the bound here is 1e-11 after 200 steps in float64.
TEST(Backends, CudaAgreesWithOpenMp) {
  if (!gpu_visible()) {
    GTEST_SKIP() << "no CUDA device visible: the CUDA backend is compared on the GPU machine";
  }
  const Scene s = scene(kVortex);
  const ParticleData omp = run_and_gather(s, MPI_COMM_WORLD, BackendKind::omp);
  const ParticleData gpu = run_and_gather(s, MPI_COMM_WORLD, BackendKind::cuda);
  ASSERT_EQ(omp.size(), gpu.size());
  for (std::size_t i = 0; i < omp.size(); ++i) ASSERT_EQ(omp.id[i], gpu.id[i]);
  const double err = max_distance(omp, gpu);
  std::printf("cuda vs omp after 200 vortex steps (float64): max distance %.3e\n", err);
  EXPECT_LT(err, 1e-11);
  const ParticleData omp32 =
      run_and_gather(scene(kVortex, {"precision=float32"}), MPI_COMM_WORLD, BackendKind::omp);
  const ParticleData gpu32 =
      run_and_gather(scene(kVortex, {"precision=float32"}), MPI_COMM_WORLD, BackendKind::cuda);
  const double err32 = max_distance(omp32, gpu32);
  std::printf("cuda vs omp after 200 vortex steps (float32): max distance %.3e\n", err32);
  EXPECT_LT(err32, 1e-4);
}

// field.math = "fast": on the host it is the exact path (bitwise); on the GPU the fast
// float32 intrinsics change the bits but stay within float32's own error of the exact path.
TEST(Backends, FastMathIsExactOnTheHostAndCloseOnTheGpu) {
  const Scene exact = scene(kVortex, {"precision=float32"});
  const Scene fast = scene(kVortex, {"precision=float32", "field.math=fast"});
  expect_bitwise_equal(run_and_gather(exact, MPI_COMM_WORLD, BackendKind::omp),
                       run_and_gather(fast, MPI_COMM_WORLD, BackendKind::omp));
  if (!gpu_visible()) {
    GTEST_SKIP() << "no CUDA device visible: the fast intrinsics are compared on the GPU machine";
  }
  const ParticleData e = run_and_gather(exact, MPI_COMM_WORLD, BackendKind::cuda);
  const ParticleData f = run_and_gather(fast, MPI_COMM_WORLD, BackendKind::cuda);
  const double err = max_distance(e, f);
  if (world_rank() == 0) std::printf("cuda float32 fast vs exact math after 200 vortex steps: %.3e\n", err);
  EXPECT_GT(err, 0.0) << "the fast path was not taken";
  EXPECT_LT(err, 1e-4);
}

// Fused sub-stepping on the device: k steps per launch give the bits of k launches.
TEST(Backends, CudaFusedStepsAreBitwiseSingleSteps) {
  if (!gpu_visible()) {
    GTEST_SKIP() << "no CUDA device visible: fused steps on the device are checked on the GPU machine";
  }
  for (const char* prec : {"precision=float64", "precision=float32"}) {
    const ParticleData one = run_and_gather(scene(kVortex, {prec}), MPI_COMM_WORLD, BackendKind::cuda);
    for (const char* k : {"migration.exchange_every=5", "migration.exchange_every=16"}) {
      const ParticleData fused = run_and_gather(scene(kVortex, {prec, k}), MPI_COMM_WORLD, BackendKind::cuda);
      if (world_rank() == 0)
        std::printf("cuda fused (%s, %s) vs single steps: max distance %.3e\n", k, prec,
                    max_distance(fused, one));
      expect_bitwise_equal(fused, one);
    }
  }
}

// Node copies (CUDA IPC between the ranks of one node) deliver what the exchange through
// MPI does: the same bits after a balance (one large exchange, which replaces the send
// buffers while the peers map the old ones) and 200 steps of small exchanges.
TEST(Backends, CudaNodeCopiesGiveTheBitsOfTheMpiExchange) {
  if (!gpu_visible()) {
    GTEST_SKIP() << "no CUDA device visible: node copies are checked on the GPU machine";
  }
  const int size = world_size();
  for (const char* every : {"migration.exchange_every=1", "migration.exchange_every=4"}) {
    const std::vector<std::string> base = {"particles.mean=[0.3, 0.6]", "balance.mode=every", "balance.every=50",
                                           every};
    std::vector<std::string> off = base, on = base;
    off.push_back("migration.node_copy=off");
    on.push_back("migration.node_copy=on");
    auto via_mpi = make_engine(scene(kVortex, off), BackendKind::cuda, MPI_COMM_WORLD);
    auto via_node = make_engine(scene(kVortex, on), BackendKind::cuda, MPI_COMM_WORLD);
    via_mpi->advance(200);
    via_node->advance(200);
    expect_bitwise_equal(gather_everywhere(*via_node, MPI_COMM_WORLD), gather_everywhere(*via_mpi, MPI_COMM_WORLD));
    const MigrationStats& n = via_node->migration_stats();
    const MigrationStats& m = via_mpi->migration_stats();
    EXPECT_EQ(n.node_copy, size > 1) << every;
    EXPECT_FALSE(m.node_copy) << every;
    EXPECT_EQ(n.sent, m.sent) << every;
    EXPECT_EQ(n.received, m.received) << every;
    // One node: every run is a device copy, no particle goes through MPI.
    EXPECT_EQ(n.messages, 0) << every;
    long long copies = n.node_copies, messages = m.messages;
    MPI_Allreduce(MPI_IN_PLACE, &copies, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
    MPI_Allreduce(MPI_IN_PLACE, &messages, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
    EXPECT_EQ(copies, messages) << every;
    if (size > 1) {
      EXPECT_GT(copies, 0) << every;
    }
  }
}

// The balancer's counts on the device: every histogram method on CUDA gives the cuts the
// OpenMP backend gives (the initial positions are the same bits: computed in float64).
TEST(Backends, CudaBalanceCutsEqualOpenMpCuts) {
  if (!gpu_visible()) {
    GTEST_SKIP() << "no CUDA device visible: the CUDA balancer is compared on the GPU machine";
  }
  const std::vector<std::string> blob = {"particles.count=200000", "particles.mean=[0.3, 0.7]",
                                         "particles.sigma=0.08", "time.steps=0"};
  auto ref = make_engine(scene(kVortex, blob), BackendKind::omp, MPI_COMM_WORLD);
  ref->rebalance();
  for (const char* m :
       {"balance.histogram=privatized", "balance.histogram=atomic", "balance.histogram=reduction"}) {
    std::vector<std::string> sets = blob;
    sets.push_back(m);
    auto gpu = make_engine(scene(kVortex, sets), BackendKind::cuda, MPI_COMM_WORLD);
    gpu->rebalance();
    EXPECT_TRUE(gpu->grid() == ref->grid()) << m;
  }
  for (int cells : {10, 1024, 20000}) {  // 20000: beyond a shared-memory block histogram
    const auto r = benchmark_histogram(BackendKind::cuda, 1000003, cells, 1);
    for (const auto& h : r) {
      EXPECT_TRUE(h.agrees) << h.method << " with " << cells << " cells";
      EXPECT_EQ(h.counted, 1000003u) << h.method << " with " << cells << " cells";
    }
  }
}

}  // namespace
}  // namespace drift::test
