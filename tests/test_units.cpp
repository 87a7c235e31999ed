// Unit tests of the host-side pieces: slice grid and layout, re-sort model,
// initial distributions, boundary rules, scene defaults and round trip, and the
// histogram methods against a plain count.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <future>
#include <limits>
#include <memory>
#include <mutex>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "drift/compensation.hpp"
#include "drift/detail/backend_omp.hpp"
#include "drift/detail/benchmarks.hpp"
#include "drift/detail/job_threads.hpp"
#include "drift/domain.hpp"
#include "drift/error.hpp"
#include "drift/initial.hpp"
#include "drift/scene.hpp"
#include "drift/detail/simulation.hpp"
#include "drift/slice_grid.hpp"
#include "helpers.hpp"

namespace drift::test {
namespace {

TEST(SliceGrid, EqualSplitOwnersAndSubdomains) {
  const SliceGrid g(2, 3, Box{0, 0, 1, 1});
  EXPECT_EQ(g.size(), 6);
  EXPECT_EQ(g.owner(0.1, 0.1), 0);
  EXPECT_EQ(g.owner(0.1, 0.5), 1);
  EXPECT_EQ(g.owner(0.1, 0.9), 2);
  EXPECT_EQ(g.owner(0.6, 0.1), 3);
  EXPECT_EQ(g.owner(0.5, 0.0), 3);   // on a cut: the upper cell
  EXPECT_EQ(g.owner(1.0, 1.0), 5);   // the upper walls belong to the last cells
  EXPECT_EQ(g.owner(-1.0, 2.0), 2);  // outside: the nearest cell
  for (int r = 0; r < g.size(); ++r) {
    const Box b = g.subdomain(r);
    EXPECT_EQ(g.owner(0.5 * (b.lo_x + b.hi_x), 0.5 * (b.lo_y + b.hi_y)), r);
    EXPECT_EQ(g.owner(b.lo_x, b.lo_y), r);
  }
}

TEST(SliceGrid, GeneralCutsPerColumn) {
  // Two columns cut at x = 0.3; the left column cut at y = 0.8, the right at y = 0.1.
  const SliceGrid g(2, 2, {0, 0.3, 1}, {0, 0.8, 1, 0, 0.1, 1});
  EXPECT_EQ(g.owner(0.2, 0.5), 0);
  EXPECT_EQ(g.owner(0.2, 0.9), 1);
  EXPECT_EQ(g.owner(0.5, 0.05), 2);
  EXPECT_EQ(g.owner(0.5, 0.5), 3);
  EXPECT_THROW(SliceGrid(2, 2, {0, 0.3, 1}, {0, 0.8, 1}), Error);
  EXPECT_THROW(SliceGrid(2, 1, {0, 0.7, 0.3}, {0, 1, 0, 1}), Error);
}

/// Counts a bin map on the host, one particle at a time.
template <class Bins>
std::vector<unsigned long long> host_count(const Bins& bins, std::size_t n, int nbins) {
  std::vector<unsigned long long> c(static_cast<std::size_t>(nbins), 0ull);
  for (std::size_t i = 0; i < n; ++i) bins(i, [&](int b) { ++c[std::size_t(b)]; });
  return c;
}

TEST(Histogram, EveryMethodMatchesAPlainCount) {
  // Two columns (x-cut 0.5); the left one refines two overlapping intervals, the right one
  // an interval ending at the top edge (counted) and a finished cut (lo == hi, no counts).
  const std::size_t n = 20000;
  std::vector<double> x(n), y(n);
  std::vector<int> dest(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    x[i] = uniform01(7, i, 0);
    y[i] = i % 97 == 0 ? 1.0 : (i % 89 == 0 ? 0.25 : uniform01(7, i, 1));  // edges on purpose
    if (i % 13 == 0) dest[i] = kHole;                                      // holes count nowhere
  }
  const std::vector<double> groups = {0.0, 0.5, 1.0}, lo = {0.0, 0.2, 0.25, 0.3}, hi = {0.5, 0.25, 1.0, 0.3};
  const std::vector<int> first = {0, 2, 4};
  const int cells = 16, nbins = 4 * cells;
  const IntervalBins<double> bins{x.data(),     y.data(),  dest.data(), 1,   groups.data(), 2,
                                  first.data(), lo.data(), hi.data(),   1.0, cells};
  const auto want = host_count(bins, n, nbins);
  EXPECT_GT(want[std::size_t(2 * cells + cells - 1)], 0u);  // the top edge landed in the last cell
  for (auto m : {HistogramMethod::privatized, HistogramMethod::atomic, HistogramMethod::reduction}) {
    std::vector<unsigned long long> got(static_cast<std::size_t>(nbins), 12345ull);  // overwritten
    OmpBackend::histogram(n, bins, nbins, m, got.data());
    EXPECT_EQ(got, want) << to_string(m);
  }
}

TEST(Histogram, BenchmarkCountsEveryParticleWithEveryMethod) {
  for (int cells : {1, 10, 1024}) {
    const auto r = benchmark_histogram(BackendKind::omp, 5000, cells, 1);
    ASSERT_EQ(r.size(), 3u);
    for (const auto& m : r) {
      EXPECT_EQ(m.counted, 5000u) << m.method;
      EXPECT_TRUE(m.agrees) << m.method;
      EXPECT_GT(m.seconds, 0.0);
    }
  }
}

TEST(Layout, NearSquareAnyRankCount) {
  EXPECT_EQ(choose_layout(1, 1.0).px, 1);
  const Layout l4 = choose_layout(4, 1.0);
  EXPECT_EQ(l4.px * 10 + l4.py, 22);
  const Layout l6 = choose_layout(6, 1.0);
  EXPECT_EQ(l6.px * 10 + l6.py, 23);  // ties go to fewer columns
  const Layout l7 = choose_layout(7, 1.0);
  EXPECT_EQ(l7.px * 10 + l7.py, 17);  // a prime: one column of 7
  const Layout l8 = choose_layout(8, 2.0);
  EXPECT_EQ(l8.px * 10 + l8.py, 42);  // a wide box gets more columns
  const Layout l64 = choose_layout(64, 1.0);
  EXPECT_EQ(l64.px * 100 + l64.py, 808);
}

TEST(Layout, GivenFactorsAreCheckedAgainstTheRanks) {
  EXPECT_EQ(choose_layout(6, 1.0, 3, 0).py, 2);
  EXPECT_EQ(choose_layout(6, 1.0, 0, 6).px, 1);
  try {
    choose_layout(4, 1.0, 3, 2);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(
        e.what(),
        "scene key 'decomposition.px' x 'decomposition.py' = 3 x 2 = 6 does not match the 4 MPI ranks");
    EXPECT_EQ(e.exit_code(), 2);
  }
  try {
    choose_layout(4, 1.0, 3, 0);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "scene key 'decomposition.px' = 3 does not divide the 4 MPI ranks");
  }
}

TEST(ResortModel, FitRecoversAAndBExactly) {
  const double A = 2.3319, B = 0.0015;  // the paper's fitted values (Fig. 9)
  std::vector<double> acc;
  for (int m = 0; m < 500; ++m) acc.push_back(A + (A + B) * m + B * m * m);
  const ResortFit f = fit_resort_model(acc);
  ASSERT_TRUE(f.ok);
  EXPECT_NEAR(f.A, A, 1e-9);
  EXPECT_NEAR(f.B, B, 1e-12);
  // eq. 19 with the paper's Tsort = 85.4: sqrt((2.3319 + 85.4) / 0.0015) = 241.8
  // (the paper prints 238, from A and B before rounding).
  EXPECT_NEAR(optimal_interval(f.A, f.B, 85.4, 1, 1e6), 241.84, 0.01);
}

TEST(ResortModel, SchedulerRefitsInAutoMode) {
  ResortScheduler s(DefragMode::auto_, 50, 4, 100000);
  for (int m = 0; m < 49; ++m) {
    s.record_step(1.0 + 0.01 * m);
    EXPECT_FALSE(s.due());
  }
  s.record_step(1.49);
  EXPECT_TRUE(s.due());
  s.record_sort(3.0);
  // Step i costs 1 + 0.01 i = A + 2 B i: A = 1, B = 0.005; S_opt = sqrt((1 + 3) / 0.005) = 28.3.
  EXPECT_NEAR(s.last_fit().B, 0.005, 1e-3);
  EXPECT_NEAR(s.interval(), 28, 1);
  ResortScheduler never(DefragMode::compact, 10);
  for (int m = 0; m < 100; ++m) never.record_step(1);
  EXPECT_FALSE(never.due());
}

TEST(Initial, PureFunctionOfSeedAndId) {
  InitialSpec s;
  s.count = 1000;
  s.seed = 42;
  const Vec2<double> a = initial_position(s, 17), b = initial_position(s, 17);
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.y, b.y);
  s.seed = 43;
  EXPECT_NE(initial_position(s, 17).x, a.x);
}

TEST(Initial, GaussianMomentsAndTruncation) {
  InitialSpec s;
  s.count = 200000;
  s.mean_x = 0.4;
  s.mean_y = 0.6;
  s.sigma = 0.05;
  double mx = 0, my = 0, vx = 0;
  for (std::uint64_t i = 0; i < s.count; ++i) {
    const auto p = initial_position(s, i);
    mx += p.x;
    my += p.y;
    vx += (p.x - 0.4) * (p.x - 0.4);
  }
  mx /= double(s.count);
  my /= double(s.count);
  EXPECT_NEAR(mx, 0.4, 5e-4);
  EXPECT_NEAR(my, 0.6, 5e-4);
  EXPECT_NEAR(std::sqrt(vx / double(s.count)), 0.05, 5e-4);
  s.mean_x = 0.0;  // half the mass outside: redrawn, so everything lies inside
  s.sigma = 0.5;
  for (std::uint64_t i = 0; i < 10000; ++i) {
    const auto p = initial_position(s, i);
    EXPECT_TRUE(p.x >= 0 && p.x < 1 && p.y >= 0 && p.y < 1);
  }
}

TEST(Initial, LatticeFillsDistinctCellCentres) {
  InitialSpec s;
  s.kind = Distribution::lattice;
  s.count = 100;
  std::set<std::pair<double, double>> seen;
  for (std::uint64_t i = 0; i < s.count; ++i) {
    const auto p = initial_position(s, i);
    seen.insert({p.x, p.y});
  }
  EXPECT_EQ(seen.size(), 100u);
  EXPECT_DOUBLE_EQ(initial_position(s, 0).x, 0.05);
  EXPECT_DOUBLE_EQ(initial_position(s, 11).y, 0.15);
}

TEST(Domain, PeriodicWrapAndClosedClamp) {
  const Domain<double> p{0, 0, 1, 1, Boundary::periodic};
  EXPECT_DOUBLE_EQ(p.apply({1.25, -0.25}).x, 0.25);
  EXPECT_DOUBLE_EQ(p.apply({1.25, -0.25}).y, 0.75);
  EXPECT_DOUBLE_EQ(p.apply({3.5, 0.5}).x, 0.5);
  EXPECT_EQ(p.apply({1.0, 0.5}).x, 0.0);
  EXPECT_EQ(p.apply({0.3, 0.5}).x, 0.3);  // inside: untouched, bit for bit
  const Domain<double> c{0, 0, 1, 1, Boundary::closed};
  EXPECT_EQ(c.apply({1.0 + 1e-15, -1e-17}).x, 1.0);
  EXPECT_EQ(c.apply({1.0 + 1e-15, -1e-17}).y, 0.0);
}

// A compensated float32 position that wraps keeps what the wrap rounds away: the image r
// plus its new compensation equals the position plus its old compensation less the
// periods moved, to the precision of the pair (the old rule, which rounded q - r first,
// lost up to half a spacing of r per wrap).
TEST(Domain, PeriodicWrapKeepsTheCompensatedValue) {
  for (const auto& [lo, hi] : {std::pair<float, float>{0.f, 1.f}, {-0.3f, 0.7f}, {0.1f, 0.9f}}) {
    const Domain<float> d{lo, lo, hi, hi, Boundary::periodic};
    const double len = double(hi - lo);  // the period the float domain wraps by
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> off(0, 1e-3), unit(-0.5, 0.5);
    double worst = 0;
    int wrapped = 0;
    for (int i = 0; i < 20000; ++i) {
      const float q = i % 2 ? float(double(lo) - off(rng)) : float(double(hi) + off(rng));
      const float c = float(unit(rng) * 1.2e-7);  // up to half a float spacing near 1
      const float r = Domain<float>::wrap(q, lo, hi);
      if (r == q) continue;
      ++wrapped;
      const float c2 = d.compensation_after(q, r, c, lo, hi);
      const double k = std::round((double(q) - double(r)) / len);
      worst = std::max(worst, std::fabs((double(r) + double(c2)) - (double(q) + double(c) - k * len)));
    }
    EXPECT_GT(wrapped, 19000) << lo << " " << hi;
    EXPECT_LT(worst, 1e-13) << "domain [" << lo << ", " << hi << ")";  // a float spacing near 1: 1.2e-7
  }
}

// The compensation rule (drift/compensation.hpp): a step of d near the largest coordinate
// X keeps log2(d / spacing(X)) bits; fewer than half the significand's bits stall.
TEST(Compensation, RuleCountsTheBitsAStepKeeps) {
  Scene s;
  s.precision = Precision::float32;
  s.dt = 0x1p-11;  // 2^-11 / 2^-23: exactly 12 bits at X = 1
  CompensationJudgement j = judge_compensation(s, 1.0);
  EXPECT_EQ(j.spacing, 0x1p-23);
  EXPECT_EQ(j.bits, 12.0);
  EXPECT_FALSE(j.stalls);
  j = judge_compensation(s, 0.9);
  EXPECT_TRUE(j.stalls);
  EXPECT_EQ(j.reason,
            "a step moves up to 0.000439 (the field's top speed 0.9 times dt), 3.69e+03 float32 spacings at 1, "
            "and keeps 11.8 bits of it: fewer than 12");
  s.lo_x = -4;  // the largest |coordinate| decides: 4's spacing is 2^-21
  j = judge_compensation(s, 1.0);
  EXPECT_EQ(j.spacing, 0x1p-21);
  EXPECT_EQ(j.bits, 10.0);
  EXPECT_TRUE(j.stalls);
  s.precision = Precision::float64;
  j = judge_compensation(s, 1.0);
  EXPECT_EQ(j.needed, 26);
  EXPECT_EQ(j.bits, 39.0);
  EXPECT_FALSE(j.stalls);
  j = judge_compensation(s, 0.0);  // a still field: nothing to judge, so off
  EXPECT_FALSE(j.stalls);
  EXPECT_EQ(j.reason, "the field is still at the start (top speed 0): no step to judge");
}

TEST(SliceGrid, FirstGridTakesTheGivenCuts) {
  const Box box{0, 0, 2, 1};
  const SliceGrid g = first_grid(6, box, 0, 0, {0.5, 1.5}, {});
  EXPECT_EQ(g.px(), 3);
  EXPECT_EQ(g.py(), 2);
  EXPECT_EQ(g.xcuts(), (std::vector<double>{0, 0.5, 1.5, 2}));
  EXPECT_EQ(g.ycuts(), (std::vector<double>{0, 0.5, 1, 0, 0.5, 1, 0, 0.5, 1}));
  const SliceGrid h = first_grid(4, box, 0, 0, {}, {0.9});
  EXPECT_EQ(h.px(), 2);
  EXPECT_EQ(h.xcuts(), (std::vector<double>{0, 1, 2}));
  EXPECT_EQ(h.ycuts(), (std::vector<double>{0, 0.9, 1, 0, 0.9, 1}));
  EXPECT_EQ(first_grid(4, box, 0, 0, {}, {}), SliceGrid(2, 2, box));  // no cuts: choose_layout's
  try {
    first_grid(4, box, 0, 0, {0.5, 1.5}, {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "scene key 'decomposition.x_cuts' (3 columns) does not divide the 4 MPI ranks");
    EXPECT_EQ(e.exit_code(), 2);
  }
  try {
    first_grid(4, box, 0, 3, {1.0}, {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "scene keys 'decomposition.x_cuts' (2 columns) and 'decomposition.py' = 3 make 6 cells, which "
                 "do not match the 4 MPI ranks");
  }
}

TEST(SliceGrid, BranchFreeSearchCountsLikeUpperBound) {
  // Every length up to 40 (the halvings depend on it), repeated values, and values on,
  // between, below and above the cuts.
  std::mt19937 g(1);
  for (int n = 0; n <= 40; ++n)
    for (int t = 0; t < 500; ++t) {
      std::vector<double> c(static_cast<std::size_t>(n));
      for (double& v : c) v = double(g() % 20);
      std::sort(c.begin(), c.end());
      const double v = double(int(g() % 23) - 1) + (g() % 2 ? 0.5 : 0.0);
      ASSERT_EQ(SliceGridView::count_le(c.data(), n, v),
                int(std::upper_bound(c.begin(), c.end(), v) - c.begin()))
          << "n = " << n << ", v = " << v;
    }
}

TEST(SliceGrid, SmallGridOwnerWithoutLoopsIsTheOwner) {
  std::mt19937 g(2);
  std::uniform_real_distribution<double> u(-0.1, 1.1);
  for (const auto& [px, py] : {std::pair{1, 1}, std::pair{1, 2}, std::pair{2, 1}, std::pair{2, 2}}) {
    std::vector<double> xc{0}, yc;
    if (px == 2) xc.push_back(0.4);
    xc.push_back(1);
    for (int c = 0; c < px; ++c) {
      yc.push_back(0);
      if (py == 2) yc.push_back(c ? 0.3 : 0.6);
      yc.push_back(1);
    }
    const SliceGrid grid(px, py, xc, yc);
    ASSERT_TRUE(grid.view().small());
    for (int t = 0; t < 2000; ++t) {
      const double x = t < 4 ? 0.4 : u(g), y = t < 2 ? 0.3 : (t < 4 ? 0.6 : u(g));  // on the cuts too
      ASSERT_EQ(grid.view().owner_small(x, y), grid.owner(x, y))
          << px << " x " << py << " at " << x << ", " << y;
    }
  }
  EXPECT_FALSE(SliceGrid(3, 1, Box{0, 0, 1, 1}).view().small());
  EXPECT_FALSE(SliceGrid(2, 3, Box{0, 0, 1, 1}).view().small());
}

// The near slices' shift (sincospi_shifted) against sin and cos of pi (x + d) in long
// double: within its reach the truncated series add no error that matters (the anchor's own
// rounding dominates), and the close series are wrong beyond theirs, so the reach decides.
TEST(NearSlices, ShiftedTrigonometryIsExactWithinItsReach) {
  std::mt19937_64 g(11);
  std::uniform_real_distribution<double> u(0, 1), unit(-1, 1);
  const long double pi_l = 3.141592653589793238462643383279502884L;
  const auto worst_error = [&](auto reach, double dmax) {
    double worst = 0;
    for (int i = 0; i < 100000; ++i) {
      const double x = u(g), d = dmax * unit(g);
      double s, c, sd, cd;
      sincospi(x, &s, &c);
      sincospi_shifted<decltype(reach)::value>(s, c, d, &sd, &cd);
      const long double w = pi_l * ((long double)x + d);
      worst = std::max({worst, double(std::fabs(sd - std::sin(w))), double(std::fabs(cd - std::cos(w)))});
    }
    return worst / std::ldexp(1.0, -53);  // in half-ulps of 1
  };
  const std::integral_constant<Reach, Reach::wide> wide;
  const std::integral_constant<Reach, Reach::close> close;
  EXPECT_LE(worst_error(wide, reach_limit(Reach::wide)), 3.0);
  EXPECT_LE(worst_error(close, reach_limit(Reach::close)), 3.0);
  EXPECT_GT(worst_error(close, reach_limit(Reach::wide)), 1e3);  // the close series, too far out

  const VortexField<double> vortex(FieldParams{});
  EXPECT_EQ(vortex.near_reach(1e-3, true), Reach::close);
  EXPECT_EQ(vortex.near_reach(1.0 / 64, true), Reach::wide);
  EXPECT_EQ(vortex.near_reach(0.02, false), std::nullopt);
  EXPECT_EQ(vortex.near_reach(0.0, false), std::nullopt);
  FieldParams fast;
  fast.fast_math = true;
  EXPECT_EQ(VortexField<float>(fast).near_reach(1e-3, true), std::nullopt);  // __sincosf per stage
  EXPECT_EQ(VortexField<float>(fast).near_reach(1e-3, false), Reach::close);
}

/// The vortex's near slice without its scaled_velocity: RK4 then multiplies by h and dt
/// itself (the path of any slice that does not scale), and must give the same step to
/// rounding.
template <class Real, Reach R>
struct UnscaledNearSlice {
  using Near = typename VortexField<Real>::template NearSlice<R>;
  using Anchor = typename Near::Anchor;
  Near near;
  Anchor anchor(Real x, Real y) const { return near.anchor(x, y); }
  Vec2<Real> velocity(const Anchor& p) const { return near.velocity(p); }
  Vec2<Real> velocity(const Anchor& p, Real dx, Real dy) const { return near.velocity(p, dx, dy); }
};

TEST(NearSlices, ScaledStageStepsAreTheMultipliedOnesToRounding) {
  static_assert(detail::has_scaled_velocity<VortexField<double>::NearSlice<Reach::close>>::value);
  static_assert(!detail::has_scaled_velocity<UnscaledNearSlice<double, Reach::close>>::value);
  const VortexField<double> vortex(FieldParams{});
  const double t = 0.3, dt = 1e-3;
  const Stages<VortexField<double>::NearSlice<Reach::close>> scaled{
      vortex.near_at<Reach::close>(t), vortex.near_at<Reach::close>(t + 0.5 * dt),
      vortex.near_at<Reach::close>(t + dt)};
  const Stages<UnscaledNearSlice<double, Reach::close>> plain{{scaled.start}, {scaled.half}, {scaled.end}};
  const Rk4 rk4{IntegratorParams{}};
  std::mt19937_64 g(13);
  std::uniform_real_distribution<double> u(0, 1);
  double worst = 0, largest = 0;
  for (int i = 0; i < 10000; ++i) {
    const Vec2<double> p{u(g), u(g)};
    const Vec2<double> a = rk4.increment(vortex, scaled, p, t, dt), b = rk4.increment(vortex, plain, p, t, dt);
    worst = std::max({worst, std::fabs(a.x - b.x), std::fabs(a.y - b.y)});
    largest = std::max({largest, std::fabs(b.x), std::fabs(b.y)});
  }
  EXPECT_GT(largest, 5e-4);  // steps of about dt |u|: the comparison is not of zeros
  EXPECT_LE(worst, 8 * std::numeric_limits<double>::epsilon() * largest);
}

/// The host's vectorised advance (AdvanceKernel::block, one SIMD loop a step) against the
/// same kernel called slot by slot: bit for bit, for every slot of a store whose length
/// is no multiple of any vector width, with holes, fused steps, both walls and Kahan.
template <class Slice, class Field>
void expect_block_matches_slots(const Field& field, Slice (Field::*slice)(double) const, Boundary boundary,
                                bool compensated, const SliceGrid& grid, double dt = 1.0 / 128) {
  const std::size_t n = 1037;
  std::mt19937_64 g(7);
  std::uniform_real_distribution<double> u(0.0, 1.0), small(-1e-17, 1e-17);
  std::vector<double> x(n), y(n), cx(n), cy(n);
  std::vector<int> dest(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    x[i] = u(g);
    y[i] = u(g);
    cx[i] = small(g);
    cy[i] = small(g);
    if (i % 17 == 5) dest[i] = kHole;
  }
  x[3] = 1.0 - 1e-12;  // about to leave through a wall or wrap
  y[4] = 1e-13;
  StepTable<Slice> steps{};
  steps.count = 3;
  for (int s = 0; s < 3; ++s) {
    steps.t[s] = 0.1 + s * dt;
    steps.step[s] = Stages<Slice>{(field.*slice)(0.1 + s * dt), (field.*slice)(0.1 + (s + 0.5) * dt),
                                  (field.*slice)(0.1 + (s + 1) * dt)};
  }
  AdvanceKernel<double, Field, Slice, Rk4> k{nullptr, nullptr, nullptr, nullptr, nullptr,
                                             field, Rk4(IntegratorParams{}), steps,
                                             Domain<double>{0, 0, 1, 1, boundary}, grid.view(),
                                             dt, grid.size() > 2 ? 2 : 0};
  auto a = std::make_tuple(x, y, cx, cy, dest), b = a;
  const auto bind = [&](auto& t) {
    k.x = std::get<0>(t).data();
    k.y = std::get<1>(t).data();
    k.cx = compensated ? std::get<2>(t).data() : nullptr;
    k.cy = compensated ? std::get<3>(t).data() : nullptr;
    k.dest = std::get<4>(t).data();
  };
  std::vector<int> by_block(n), by_slot(n);
  bind(a);
  k.block(0, int(n), by_block.data());
  bind(b);
  for (std::size_t i = 0; i < n; ++i) by_slot[i] = k(i);
  EXPECT_EQ(by_block, by_slot);
  EXPECT_EQ(std::get<0>(a), std::get<0>(b));
  EXPECT_EQ(std::get<1>(a), std::get<1>(b));
  EXPECT_EQ(std::get<2>(a), std::get<2>(b));
  EXPECT_EQ(std::get<3>(a), std::get<3>(b));
  EXPECT_EQ(std::get<4>(a), std::get<4>(b));
  EXPECT_NE(std::get<0>(a), x);  // it did move them
}

TEST(HostAdvance, VectorisedBlockIsBitwiseTheSlotBySlotKernel) {
  const VortexField<double> vortex(FieldParams{});
  const RotationField<double> rotation(FieldParams{});
  // 2 x 3 looks owners up with loops; 1 x 1 and 2 x 2 (small grids) in the vectorised loop.
  for (const auto& [px, py] : {std::pair{2, 3}, std::pair{1, 1}, std::pair{2, 2}}) {
    const SliceGrid grid(px, py, Box{0, 0, 1, 1});
    for (const Boundary b : {Boundary::periodic, Boundary::closed})
      for (const bool kahan : {false, true}) {
        SCOPED_TRACE(std::to_string(px) + " x " + std::to_string(py) +
                     (b == Boundary::periodic ? ", periodic" : ", closed") + (kahan ? ", Kahan" : ""));
        expect_block_matches_slots(vortex, &VortexField<double>::near_at<Reach::wide>, b, kahan, grid);
        expect_block_matches_slots(vortex, &VortexField<double>::near_at<Reach::close>, b, kahan, grid, 1e-3);
        expect_block_matches_slots(vortex, &VortexField<double>::at, b, kahan, grid);
        expect_block_matches_slots(rotation, &RotationField<double>::at, b, kahan, grid);
      }
  }
}

TEST(Scene, DefaultsAndOverrides) {
  const Scene s =
      scene("", {"time.dt=0.5", "particles.count=10", "field.type=\"uniform\"", "integrator=heun"});
  EXPECT_EQ(s.dt, 0.5);
  EXPECT_EQ(s.initial.count, 10u);
  EXPECT_EQ(s.field_type, "uniform");
  EXPECT_EQ(s.integrator, "heun");
  EXPECT_EQ(s.initial.region_hi_x, 1.0);  // region defaults to the domain
}

TEST(Scene, ResolvedTomlRoundTrips) {
  const Scene a = scene("[particles]\ncount = 77\n[domain]\nhi = [2.0, 1.0]\nboundary = \"periodic\"\n",
                        {"memory.defrag=auto", "output.final_csv=f.csv"});
  const Scene b = parse_scene(to_toml(a), "resolved");
  EXPECT_EQ(to_toml(b).substr(to_toml(b).find('\n')), to_toml(a).substr(to_toml(a).find('\n')));
  EXPECT_EQ(b.initial.count, 77u);
  EXPECT_EQ(b.hi_x, 2.0);
  EXPECT_EQ(b.defrag, DefragMode::auto_);
  EXPECT_EQ(b.final_csv, "f.csv");
}

TEST(Scene, ShippedScenesAreValid) {
  for (const char* name : {"vortex", "uniform", "rotation", "vortex_balanced", "rotation_balanced"}) {
    const Scene s = load_scene(std::string(DRIFT_SCENES) + "/" + name + ".toml");
    EXPECT_EQ(s.name, name);
  }
  const Scene v = load_scene(std::string(DRIFT_SCENES) + "/vortex.toml");
  EXPECT_EQ(v.initial.count, 4096u);
  EXPECT_EQ(v.steps, 800);
  EXPECT_EQ(v.dt, 0.01);
  const Scene r = load_scene(std::string(DRIFT_SCENES) + "/rotation.toml");
  EXPECT_EQ(r.dt, 1e-6);
  EXPECT_EQ(r.steps, 10000);
}

}  // namespace
TEST(JobThreads, JobsRunOnThreadsThatOutliveThemAndTheirResultsComeThroughFutures) {
  detail::JobThreads one(1);
  EXPECT_EQ(one.size(), 1u);
  // A result, a move-only job, and the same thread for the next job: it did not end.
  std::unique_ptr<int> owned = std::make_unique<int>(7);
  std::future<int> a = one.submit([p = std::move(owned)] { return *p * 6; });
  EXPECT_EQ(a.get(), 42);
  std::future<std::thread::id> first = one.submit([] { return std::this_thread::get_id(); });
  const std::thread::id id = first.get();
  EXPECT_NE(id, std::this_thread::get_id());
  EXPECT_EQ(one.submit([] { return std::this_thread::get_id(); }).get(), id);
  // What a job throws comes through its future; the thread runs the next job.
  std::future<int> bad = one.submit([]() -> int { throw std::runtime_error("cannot read 'f3.vti'"); });
  try {
    bad.get();
    ADD_FAILURE() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "cannot read 'f3.vti'");
  }
  // One thread runs its jobs in the order given.
  std::vector<int> order;
  std::vector<std::future<void>> done;
  for (int k = 0; k < 20; ++k) done.push_back(one.submit([&order, k] { order.push_back(k); }));
  for (auto& d : done) d.get();
  std::vector<int> expected(20);
  for (int k = 0; k < 20; ++k) expected[std::size_t(k)] = k;
  EXPECT_EQ(order, expected);
  // Two threads give every result; jobs still queued when the threads go are run first.
  int ran = 0;
  {
    std::mutex m;  // before the threads: it outlives the jobs they run on their way out
    detail::JobThreads two(2);
    std::vector<std::future<int>> counts;
    for (int k = 0; k < 10; ++k) counts.push_back(two.submit([k] { return k; }));
    int sum = 0;
    for (auto& c : counts) sum += c.get();
    EXPECT_EQ(sum, 45);
    for (int k = 0; k < 30; ++k)
      two.submit([&ran, &m] {
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
        std::lock_guard<std::mutex> l(m);
        ++ran;
      });
  }
  EXPECT_EQ(ran, 30);
}

}  // namespace drift::test
