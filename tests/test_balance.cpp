// The slice-grid load balancer under mpiexec: balanced loads within the stated
// tolerance, nothing lost, owners right, deterministic cuts, unchanged physics,
// and pathological inputs that must not hang or collapse a subdomain.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "drift/balance.hpp"
#include "drift/initial.hpp"
#include "drift/output.hpp"
#include "helpers.hpp"

namespace drift::test {
namespace {

const char* kBlob = R"(
[particles]
count = 100000
distribution = "gaussian"
mean = [0.3, 0.7]
sigma = 0.08
[balance]
tolerance = 0.01
[time]
dt = 0.01
steps = 0
)";

void expect_conserved_and_owned(const Engine& e, std::uint64_t n) {
  const ParticleData p = e.local_particles();
  long long count = (long long)p.size(), all = 0, bad = 0, bad_all = 0;
  std::uint64_t h = 0, h_all = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    h += mix64(p.id[i]);
    bad += e.grid().owner(p.x[i], p.y[i]) != e.rank();
  }
  MPI_Allreduce(&count, &all, 1, MPI_LONG_LONG, MPI_SUM, e.comm());
  MPI_Allreduce(&bad, &bad_all, 1, MPI_LONG_LONG, MPI_SUM, e.comm());
  MPI_Allreduce(&h, &h_all, 1, MPI_UINT64_T, MPI_SUM, e.comm());
  std::uint64_t want = 0;
  for (std::uint64_t i = 0; i < n; ++i) want += mix64(i);
  EXPECT_EQ(all, (long long)n);
  EXPECT_EQ(h_all, want);
  EXPECT_EQ(bad_all, 0);
}

// decomposition.x_cuts: the first grid has the given cuts, one column a rank, and each
// rank holds the uniform particles of its column.
TEST(Balance, GivenCutsMakeTheFirstGrid) {
  const int w = world_size();
  std::string cuts;
  std::vector<double> want{0.0};
  for (int i = 1; i < w; ++i) {
    const double c = double(i) * i / (double(w) * w);  // narrower columns on the left
    cuts += (i > 1 ? ", " : "") + std::to_string(c);
    want.push_back(std::stod(std::to_string(c)));
  }
  want.push_back(1.0);
  const std::uint64_t n = 200000;
  auto e = make_engine(scene("[particles]\ncount = " + std::to_string(n) +
                             "\ndistribution = \"uniform\"\n[decomposition]\nx_cuts = [" + cuts +
                             "]\n[time]\ndt = 0.01\nsteps = 0\n"),
                       BackendKind::omp, MPI_COMM_WORLD);
  EXPECT_EQ(e->grid().px(), w);
  EXPECT_EQ(e->grid().py(), 1);
  EXPECT_EQ(e->grid().xcuts(), want);
  const int c = e->grid().column_of(e->rank());
  const double expected = double(n) * (want[c + 1] - want[c]);
  // Binomial: within 6 standard deviations.
  EXPECT_NEAR(double(e->local_count()), expected, 6 * std::sqrt(expected) + 1) << "column " << c;
  expect_conserved_and_owned(*e, n);
}

TEST(Balance, OneBalanceEvensTheLoad) {
  auto e = make_engine(scene(kBlob), BackendKind::omp, MPI_COMM_WORLD);
  const double before = e->load_history().back().max_over_mean;
  e->rebalance();
  long long v[2] = {e->local_count(), -e->local_count()}, r[2];
  MPI_Allreduce(v, r, 2, MPI_LONG_LONG, MPI_MAX, MPI_COMM_WORLD);
  const double mean = 100000.0 / world_size();
  const double ratio = double(r[0]) / mean;
  if (e->rank() == 0)
    std::printf("%d ranks (%d x %d): max/mean %.4f before, %.4f after one balance; min %lld\n", world_size(),
                e->grid().px(), e->grid().py(), before, ratio, -r[1]);
  // Each rank's count is bounded by the errors of its four cuts: 4 x tolerance.
  EXPECT_LE(ratio, 1.04);
  EXPECT_GE(double(-r[1]) / mean, 0.96);
  expect_conserved_and_owned(*e, 100000);
}

// A balancing run on several ranks keeps room for 1.1 times the mean count on every rank
// from the start, so that a balance's arrivals need no allocation; a run that does not
// balance gives a rank the room of its first share only.
TEST(Balance, BalancingRunsKeepRoomForTheMean) {
  if (world_size() == 1) GTEST_SKIP() << "one rank has nothing to balance";
  const double room = 1.1 * 100000.0 / world_size();
  for (const char* mode : {"balance.mode=every", "balance.mode=off"}) {
    auto e = make_engine(scene(kBlob, {mode}), BackendKind::omp, MPI_COMM_WORLD);
    long long least = e->local_capacity(), all = 0;
    MPI_Allreduce(&least, &all, 1, MPI_LONG_LONG, MPI_MIN, MPI_COMM_WORLD);
    if (std::string(mode) == "balance.mode=every") {
      EXPECT_GE(double(all), std::floor(room)) << mode;
      e->rebalance();
      EXPECT_GE(e->local_capacity(), e->local_slots());
      expect_conserved_and_owned(*e, 100000);
    } else {
      EXPECT_LT(double(all), std::floor(room)) << mode;
    }
  }
}

// summary.json splits a balance's migration into the exchange's phases, kept apart from
// the steps' own exchanges: they account for (at most) the migration's time.
TEST(Balance, SummarySplitsTheMigrationIntoTheExchangePhases) {
  auto e = make_engine(scene(kBlob), BackendKind::omp, MPI_COMM_WORLD);
  const std::string before = summary_json(*e, 1.0, 0.0, 0);
  e->rebalance();
  const std::string after = summary_json(*e, 1.0, 0.0, 0);
  if (e->rank() != 0) return;
  const auto b = nlohmann::json::parse(before), a = nlohmann::json::parse(after);
  const auto& split = a["balance_migrate_phases"];
  double parts = 0;
  for (const char* p : {"pack", "transfer", "mpi", "unpack", "resort"}) {
    EXPECT_EQ(b["balance_migrate_phases"][p]["total_seconds_max"].get<double>(), 0.0) << p;
    parts += split[p]["total_seconds_mean"].get<double>();
  }
  if (world_size() > 1) {  // one rank has nothing to move
    EXPECT_GT(split["pack"]["total_seconds_max"].get<double>(), 0.0);
    EXPECT_GT(split["mpi"]["total_seconds_max"].get<double>(), 0.0);
  }
  EXPECT_LE(parts, a["phases"]["balance_migrate"]["total_seconds_mean"].get<double>());
  // No step ran: the steps' own exchange phases saw nothing of the balance.
  EXPECT_EQ(a["phases"]["pack"]["total_seconds_max"].get<double>(),
            b["phases"]["pack"]["total_seconds_max"].get<double>());
}

TEST(Balance, CutsAreDeterministic) {
  auto a = make_engine(scene(kBlob), BackendKind::omp, MPI_COMM_WORLD);
  auto b = make_engine(scene(kBlob), BackendKind::omp, MPI_COMM_WORLD);
  a->rebalance();
  b->rebalance();
  EXPECT_TRUE(a->grid() == b->grid());
}

// A balance of counts cuts both axes before it moves anything (one migration); one with an
// even weight on every rank cuts the rows after the particles are in their columns (two).
// Both must give the same grid, and every particle must end at its owner.
TEST(Balance, OneMigrationGivesTheSameGridAsTwo) {
  for (const char* blob : {"particles.mean=[0.3, 0.7]", "particles.mean=[0.8, 0.2]"}) {
    auto once = make_engine(scene(kBlob, {blob}), BackendKind::omp, MPI_COMM_WORLD);
    auto twice = make_engine(scene(kBlob, {blob}), BackendKind::omp, MPI_COMM_WORLD);
    once->rebalance();
    twice->rebalance_weighted(1.0);
    EXPECT_TRUE(once->grid() == twice->grid()) << blob;
    expect_conserved_and_owned(*once, 100000);
    expect_conserved_and_owned(*twice, 100000);
    long long counts[2] = {once->local_count(), twice->local_count()};
    EXPECT_EQ(counts[0], counts[1]) << blob;
  }
}

TEST(Balance, EveryHistogramMethodGivesTheSameCuts) {
  auto a = make_engine(scene(kBlob, {"balance.histogram=privatized"}), BackendKind::omp, MPI_COMM_WORLD);
  a->rebalance();
  for (const char* m : {"balance.histogram=atomic", "balance.histogram=reduction"}) {
    auto b = make_engine(scene(kBlob, {m}), BackendKind::omp, MPI_COMM_WORLD);
    b->rebalance();
    EXPECT_TRUE(a->grid() == b->grid()) << m;
  }
}

TEST(Balance, EmptyColumnsAndRows) {
  // Every particle in a thin strip x in [0.40, 0.41): after the x pass most columns hold
  // (almost) nothing, and their y passes work on empty sums.
  auto e = make_engine(scene(kBlob, {"particles.distribution=uniform", "particles.region_lo=[0.40, 0.0]",
                                     "particles.region_hi=[0.41, 1.0]", "particles.count=4000"}),
                       BackendKind::omp, MPI_COMM_WORLD);
  e->rebalance();
  expect_conserved_and_owned(*e, 4000);
  for (int r = 0; r < e->grid().size(); ++r) {
    const Box b = e->grid().subdomain(r);
    EXPECT_GT(b.hi_x - b.lo_x, 0.0);
    EXPECT_GT(b.hi_y - b.lo_y, 0.0);
  }
}

TEST(Balance, BalancingNeverChangesTrajectories) {
  const std::vector<std::string> run = {"particles.count=5000", "time.steps=120"};
  std::vector<std::string> every = run;
  every.push_back("balance.mode=every");
  every.push_back("balance.every=7");
  std::vector<std::string> threshold = run;
  threshold.push_back("balance.mode=threshold");
  std::vector<std::string> automatic = run;
  automatic.push_back("balance.mode=auto");
  const ParticleData ref = run_and_gather(scene(kBlob, run), MPI_COMM_WORLD);
  for (const auto& sets : {every, threshold, automatic}) {
    const ParticleData p = run_and_gather(scene(kBlob, sets), MPI_COMM_WORLD);
    expect_bitwise_equal(p, ref);
  }
}

// Work weights: rank 0's particles cost 3 times the others'. Balancing the counts leaves
// rank 0 with 3P/(P + 2) times the mean work; balancing the work evens it out. (On one
// rank both are 1: the weighted balance runs and changes nothing.)
TEST(Balance, WeightedBalanceEvensTheWork) {
  const int p = world_size();
  const auto work_over_mean = [&](const Engine& e) {
    const double mine = double(e.local_count()) * (e.rank() == 0 ? 3.0 : 1.0);
    double max = 0, sum = 0;
    MPI_Allreduce(&mine, &max, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
    MPI_Allreduce(&mine, &sum, 1, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
    return max / (sum / p);
  };
  const Scene s = scene(kBlob);
  auto counts = make_engine(s, BackendKind::omp, MPI_COMM_WORLD);
  counts->rebalance();
  // Weights are measured per rank, so they describe the particles each rank holds: they
  // are applied from a balanced state, where every rank holds its own region's particles.
  auto work = make_engine(s, BackendKind::omp, MPI_COMM_WORLD);
  work->rebalance();
  // The rows pass weighs the particles a column pass brought in by their new holder, so
  // one weighted balance gets most of the way and a few more converge.
  work->rebalance_weighted(work->rank() == 0 ? 3.0 : 1.0);
  const double by_work_once = work_over_mean(*work);
  for (int k = 0; k < 2; ++k) work->rebalance_weighted(work->rank() == 0 ? 3.0 : 1.0);
  const double by_count = work_over_mean(*counts), by_work = work_over_mean(*work);
  if (work->rank() == 0)
    std::printf(
        "%d ranks: max/mean work %.3f balancing counts, %.3f after one work balance, %.3f after three\n", p,
        by_count, by_work_once, by_work);
  EXPECT_NEAR(by_count, 3.0 * p / (p + 2), 0.1);
  EXPECT_LT(by_work_once, 1.3);
  EXPECT_LT(by_work, 1.08);
  expect_conserved_and_owned(*work, 100000);
  // Equal weights everywhere are the count balance, cut for cut.
  auto equal = make_engine(s, BackendKind::omp, MPI_COMM_WORLD);
  equal->rebalance_weighted(2.0);
  EXPECT_EQ(equal->grid().xcuts(), counts->grid().xcuts());
}

// balance.weight = "time" weighs by measured advance times, which differ from run to
// run; the trajectories do not depend on who holds a particle, so they are unchanged.
TEST(Balance, TimeWeightsNeverChangeTrajectories) {
  const std::vector<std::string> run = {"particles.count=3000", "time.steps=60", "integrator=rk45"};
  std::vector<std::string> timed = run;
  timed.push_back("balance.mode=every");
  timed.push_back("balance.every=10");
  timed.push_back("balance.weight=time");
  const Scene s = scene(kBlob, timed);
  EXPECT_EQ(s.balance.weight, BalanceWeight::time);
  const ParticleData ref = run_and_gather(scene(kBlob, run), MPI_COMM_WORLD);
  expect_bitwise_equal(run_and_gather(s, MPI_COMM_WORLD), ref);
}

TEST(Balance, ThresholdTriggerKeepsTheLoadBelowIt) {
  auto e =
      make_engine(scene(kBlob, {"particles.count=20000", "balance.mode=threshold", "balance.threshold=0.2"}),
                  BackendKind::omp, MPI_COMM_WORLD);
  e->advance(200);
  for (const LoadRecord& l : e->load_history())
    if (l.step > 0 && world_size() > 1) {
      const double mean = 20000.0 / world_size();
      EXPECT_LE((double(l.max) - mean) / mean, 0.2 + 1e-9) << "step " << l.step;
    }
  expect_conserved_and_owned(*e, 20000);
}

TEST(Balance, AllParticlesAtOnePointKeepMinimumWidth) {
  // sigma far below min_width: every particle at (almost) the same point.
  auto e =
      make_engine(scene(kBlob, {"particles.count=1000", "particles.sigma=1e-12", "balance.min_width=0.01"}),
                  BackendKind::omp, MPI_COMM_WORLD);
  e->rebalance();
  for (int r = 0; r < e->grid().size(); ++r) {
    const Box b = e->grid().subdomain(r);
    EXPECT_GE(b.hi_x - b.lo_x, 0.01 - 1e-12);
    EXPECT_GE(b.hi_y - b.lo_y, 0.01 - 1e-12);
  }
  expect_conserved_and_owned(*e, 1000);
  e->advance(3);  // and the run goes on
  expect_conserved_and_owned(*e, 1000);
}

TEST(Balance, FewerDistinctPositionsThanRanks) {
  auto e = make_engine(scene(kBlob, {"particles.count=2", "particles.distribution=lattice"}),
                       BackendKind::omp, MPI_COMM_WORLD);
  e->rebalance();
  expect_conserved_and_owned(*e, 2);
}

TEST(Balance, SingleColumnAndSingleRowLayouts) {
  const std::string n = std::to_string(world_size());
  for (const auto& layout : {std::vector<std::string>{"decomposition.px=1", "decomposition.py=" + n},
                             std::vector<std::string>{"decomposition.px=" + n, "decomposition.py=1"}}) {
    auto e = make_engine(scene(kBlob, layout), BackendKind::omp, MPI_COMM_WORLD);
    e->rebalance();
    long long v = e->local_count(), mx = 0;
    MPI_Allreduce(&v, &mx, 1, MPI_LONG_LONG, MPI_MAX, MPI_COMM_WORLD);
    EXPECT_LE(double(mx) / (100000.0 / world_size()), 1.03);
    expect_conserved_and_owned(*e, 100000);
  }
}

TEST(Balance, AutoModeBalancesAnImbalancedRun) {
  // Before the first balance its cost is unknown (zero), so the first imbalanced step
  // balances; later decisions depend on measured times and are not asserted here.
  auto e = make_engine(scene(kBlob, {"particles.count=20000", "balance.mode=auto"}), BackendKind::omp,
                       MPI_COMM_WORLD);
  e->advance(50);
  if (world_size() > 1) {
    const LoadRecord& first = e->load_history().at(1);
    EXPECT_TRUE(first.balanced);
    EXPECT_LE(first.max_over_mean, 1.04);
  }
  expect_conserved_and_owned(*e, 20000);
}

TEST(AutoBalanceRule, BalancesOnceTheLossExceedsTheCost) {
  AutoBalanceRule r;
  EXPECT_TRUE(r.record(1.0, 2.0));  // no cost known yet: balance at the first loss
  r.balanced(3.0);
  EXPECT_FALSE(r.record(1.0, 1.0));  // balanced steps lose nothing
  EXPECT_FALSE(r.record(2.0, 2.0));  // lost 1.0 of 3.0
  EXPECT_FALSE(r.record(2.0, 2.0));  // lost 2.0
  EXPECT_TRUE(r.record(4.0, 2.0));   // lost 4.0 > 3.0
}

TEST(CutSearch, RefinesUntilWithinTolerance) {
  // 100 particles in cell 2 of 4 on [0, 1): the cut for 2 parts lands inside that cell.
  CutSearch s = start_cut_search({100}, {2}, 0.0, 1.0, 4);
  ASSERT_EQ(s.cuts.size(), 1u);
  EXPECT_TRUE(refine_cuts(s, {0, 0, 100, 0}, 1.0, 1e-9, false));
  EXPECT_DOUBLE_EQ(s.cuts[0].lo, 0.5);
  EXPECT_DOUBLE_EQ(s.cuts[0].hi, 0.75);
  EXPECT_FALSE(refine_cuts(s, {25, 25, 25, 25}, 1.0, 1e-9, false));
  EXPECT_DOUBLE_EQ(s.cuts[0].value, 0.625);
}

TEST(CutSearch, SeparatedCutsKeepMinimumWidth) {
  const auto v = separate_cuts({0.5, 0.5, 0.5}, 4, 0.0, 1.0, 0.1);
  ASSERT_EQ(v.size(), 5u);
  for (int k = 0; k < 4; ++k) EXPECT_GE(v[k + 1] - v[k], 0.1 - 1e-12);
  EXPECT_EQ(v.front(), 0.0);
  EXPECT_EQ(v.back(), 1.0);
}

}  // namespace
}  // namespace drift::test
