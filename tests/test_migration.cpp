// Distributed invariants, run under mpiexec at several rank counts: nothing is
// lost or duplicated by an exchange, every particle lives on its owner, and the
// result does not depend on the number of ranks or on the memory scheme.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <vector>

#include "drift/detail/backend_omp.hpp"
#include "drift/initial.hpp"
#include "drift/detail/migration.hpp"
#include "helpers.hpp"
#include "stores.hpp"

namespace drift::test {
namespace {

/// Count and an order-free id checksum over all ranks.
std::pair<long long, std::uint64_t> census(const Engine& e) {
  const ParticleData p = e.local_particles();
  long long n = (long long)p.size(), total = 0;
  std::uint64_t h = 0, all = 0;
  for (auto id : p.id) h += mix64(id);
  MPI_Allreduce(&n, &total, 1, MPI_LONG_LONG, MPI_SUM, e.comm());
  MPI_Allreduce(&h, &all, 1, MPI_UINT64_T, MPI_SUM, e.comm());
  return {total, all};
}

std::uint64_t expected_checksum(std::uint64_t n) {
  std::uint64_t h = 0;
  for (std::uint64_t i = 0; i < n; ++i) h += mix64(i);
  return h;
}

/// Every local particle lies in this rank's subdomain (the owner invariant).
void expect_owned(const Engine& e) {
  const ParticleData p = e.local_particles();
  long long bad = 0;
  for (std::size_t i = 0; i < p.size(); ++i) bad += e.grid().owner(p.x[i], p.y[i]) != e.rank();
  long long all = 0;
  MPI_Allreduce(&bad, &all, 1, MPI_LONG_LONG, MPI_SUM, e.comm());
  EXPECT_EQ(all, 0) << "particles on a rank that does not own them";
}

const char* kCrossing = R"(
[particles]
count = 3000
distribution = "uniform"
[domain]
boundary = "periodic"
[field]
type = "uniform"
u = 0.7
v = -0.45
[time]
dt = 0.05
steps = 40
)";

TEST(Migration, CountAndIdsConservedAndOwnedAfterEveryExchange) {
  for (const char* defrag : {"compact", "interval"}) {
    const Scene s = scene(kCrossing, {std::string("memory.defrag=") + defrag, "memory.sort_interval=5"});
    auto e = make_engine(s, BackendKind::omp, MPI_COMM_WORLD);
    const std::uint64_t want = expected_checksum(3000);
    long long sent = 0;
    for (int k = 0; k < 40; ++k) {
      e->advance(1);
      const auto [n, h] = census(*e);
      ASSERT_EQ(n, 3000) << defrag << " step " << e->step();
      ASSERT_EQ(h, want) << defrag << " step " << e->step();
      expect_owned(*e);
    }
    sent = e->migration_stats().sent;
    long long all = 0;
    MPI_Allreduce(&sent, &all, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
    if (world_size() > 1) {
      EXPECT_GT(all, 3000) << "the scene should make particles cross every step";
    }
  }
}

TEST(Migration, ResultIndependentOfRankCount) {
  const char* vortex = R"(
[particles]
count = 2000
sigma = 0.15
mean = [0.5, 0.6]
[time]
dt = 0.01
steps = 150
)";
  for (const char* text : {vortex, kCrossing}) {
    // Plain, and float32 with compensated positions (the compensation travels with the particle).
    for (const std::vector<std::string>& sets :
         {std::vector<std::string>{}, std::vector<std::string>{"precision=float32", "compensation=kahan"}}) {
      const Scene s = scene(text, sets);
      const ParticleData many = run_and_gather(s, MPI_COMM_WORLD);
      const ParticleData one = run_and_gather(s, MPI_COMM_SELF);  // the 1-rank run, on every rank
      expect_bitwise_equal(many, one);
    }
  }
}

TEST(Migration, MultiHopCrossesSeveralSubdomainsPerStep) {
  // |u dt| = 0.85 and |v dt| = 0.63 of a unit box: with 2+ ranks per axis a step jumps
  // over whole subdomains, and the exact answer is known.
  const Scene s =
      scene(kCrossing, {"field.u=2.3", "field.v=-1.7", "time.dt=0.37", "time.steps=25",
                        "decomposition.px=" + std::to_string(world_size()), "decomposition.py=1"});
  auto e = make_engine(s, BackendKind::omp, MPI_COMM_WORLD);
  const ParticleData start = e->gather_particles(0);
  e->advance(s.steps);
  const auto [n, h] = census(*e);
  EXPECT_EQ(n, 3000);
  EXPECT_EQ(h, expected_checksum(3000));
  expect_owned(*e);
  const ParticleData end = e->gather_particles(0);
  if (e->rank() == 0) {
    ParticleData exact = start;
    const double t = s.dt * double(s.steps);
    for (std::size_t i = 0; i < exact.size(); ++i) {
      exact.x[i] += 2.3 * t;
      exact.y[i] += -1.7 * t;
    }
    EXPECT_LT(max_distance(end, exact, 1.0), 1e-11);
  }
  expect_bitwise_equal(
      run_and_gather(s, MPI_COMM_WORLD),
      run_and_gather(scene(kCrossing, {"field.u=2.3", "field.v=-1.7", "time.dt=0.37", "time.steps=25"}),
                     MPI_COMM_SELF));
}

TEST(Migration, MoreRanksThanParticlesAndEmptyRanks) {
  const Scene s = scene(kCrossing, {"particles.count=3", "time.steps=30"});
  auto e = make_engine(s, BackendKind::omp, MPI_COMM_WORLD);
  for (int k = 0; k < 30; ++k) {
    e->advance(1);
    const auto [n, h] = census(*e);
    ASSERT_EQ(n, 3);
    ASSERT_EQ(h, expected_checksum(3));
    expect_owned(*e);
  }
  const ParticleData all = e->gather_particles(0);  // collective; only rank 0 holds the set
  if (world_rank() == 0) expect_bitwise_equal(all, run_and_gather(s, MPI_COMM_SELF));
}

TEST(Migration, AllParticlesInOneSubdomainMoveTogether) {
  // A tight blob: every particle starts on one rank and the whole blob crosses
  // from subdomain to subdomain.
  const Scene s = scene(kCrossing, {"particles.distribution=gaussian", "particles.mean=[0.1, 0.9]",
                                    "particles.sigma=1e-4", "time.steps=60"});
  auto e = make_engine(s, BackendKind::omp, MPI_COMM_WORLD);
  long long busy = e->local_count() > 0, ranks_with = 0;
  MPI_Allreduce(&busy, &ranks_with, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  EXPECT_EQ(ranks_with, 1);
  for (int k = 0; k < 60; ++k) {
    e->advance(1);
    const auto [n, h] = census(*e);
    ASSERT_EQ(n, 3000);
    ASSERT_EQ(h, expected_checksum(3000));
  }
  expect_owned(*e);
}

TEST(Migration, DefragModesAndExchangeIntervalGiveIdenticalStates) {
  const Scene base = scene(kCrossing, {"time.steps=37"});
  const ParticleData ref = run_and_gather(base, MPI_COMM_WORLD);
  for (const std::vector<std::string>& sets :
       {std::vector<std::string>{"memory.defrag=interval", "memory.sort_interval=6"},
        std::vector<std::string>{"memory.defrag=auto", "memory.sort_interval=3"},
        std::vector<std::string>{"migration.exchange_every=4"},      // fused launches of 4 steps
        std::vector<std::string>{"migration.exchange_every=20"}}) {  // of 16 and 4 (kMaxFusedSteps)
    std::vector<std::string> all = sets;
    all.push_back("time.steps=37");
    expect_bitwise_equal(run_and_gather(scene(kCrossing, all), MPI_COMM_WORLD), ref);
  }
}

TEST(Migration, CompensatedPositionsSurviveHolesAndResorts) {
  // The compensation arrays are packed, unpacked and defragmented with the positions.
  const std::vector<std::string> k = {"precision=float32", "compensation=kahan", "time.steps=37"};
  const ParticleData ref = run_and_gather(scene(kCrossing, k), MPI_COMM_WORLD);
  std::vector<std::string> interval = k;
  interval.insert(interval.end(), {"memory.defrag=interval", "memory.sort_interval=5"});
  expect_bitwise_equal(run_and_gather(scene(kCrossing, interval), MPI_COMM_WORLD), ref);
  const ParticleData plain =
      run_and_gather(scene(kCrossing, {"precision=float32", "time.steps=37"}), MPI_COMM_WORLD);
  if (world_rank() == 0) {
    EXPECT_GT(max_distance(plain, ref), 0.0);  // the compensation is in the reported positions
  }
}

/// Slots out of the cell order of sort_by_cell (CellKey, computed here on the host): the
/// live particles' cells of the rank's subdomain, column by column, must not decrease.
long long out_of_cell_order(const Engine& e) {
  const ParticleState s = e.local_state();
  const Box b = e.grid().subdomain(e.rank());
  const auto cell = [&](std::size_t i) {
    const auto at = [](double v, double lo, double hi) {
      const double c = (v - lo) * (kOrderCells / (hi - lo));
      return c < 0 ? 0 : c >= kOrderCells ? kOrderCells - 1 : int(c);
    };
    return std::int64_t(at(s.x[i], b.lo_x, b.hi_x)) * kOrderCells + at(s.y[i], b.lo_y, b.hi_y);
  };
  long long bad = 0;
  for (std::size_t i = 1; i < s.size(); ++i) {
    const auto a = cell(i - 1), c = cell(i);
    bad += c < a;
  }
  return bad;
}

/// This rank's particles by id.
ParticleState by_id(ParticleState s) {
  std::vector<std::size_t> order(s.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return s.id[a] < s.id[b]; });
  ParticleState o;
  for (std::size_t i : order) {
    o.id.push_back(s.id[i]);
    o.x.push_back(s.x[i]);
    o.y.push_back(s.y[i]);
  }
  return o;
}

// memory.order = "cells": the initial exchange and every re-sort leave the live particles
// in the cell order of the rank's subdomain, without holes, and the run is the same,
// particle for particle, as with the slots' order.
TEST(Migration, CellOrderSortsTheSlotsAndKeepsTheRun) {
  const auto with = [](const char* order) {
    return make_engine(scene(kCrossing, {"memory.defrag=interval", "memory.sort_interval=6",
                                         "particles.count=20000", std::string("memory.order=") + order}),
                       BackendKind::omp, MPI_COMM_WORLD);
  };
  auto cells = with("cells"), slots = with("slots");
  long long bad[3] = {out_of_cell_order(*cells), out_of_cell_order(*slots), 0}, all[3];
  MPI_Allreduce(bad, all, 2, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  EXPECT_EQ(all[0], 0);
  EXPECT_GT(all[1], 0);  // the check can fail: the slots' order is by id, not by cell
  cells->advance(36);  // re-sorts after steps 6, 12, ..., 36
  slots->advance(36);
  EXPECT_EQ(cells->resort().sorts(), 6);
  bad[2] = out_of_cell_order(*cells);
  MPI_Allreduce(bad + 2, all + 2, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  EXPECT_EQ(all[2], 0);
  EXPECT_EQ(cells->local_slots(), cells->local_count());  // no holes after a re-sort
  const ParticleState a = by_id(cells->local_state()), b = by_id(slots->local_state());
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.y, b.y);
  const auto [n, h] = census(*cells);
  EXPECT_EQ(n, 20000);
  EXPECT_EQ(h, expected_checksum(20000));
  expect_owned(*cells);
}

// memory.order's default, "auto": the cells' order where particles can leave (several
// ranks), the slots' order on one rank, where nothing leaves and the sort buys nothing.
TEST(Migration, DefaultOrderIsCellsOnSeveralRanksOnly) {
  int ranks = 0;
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  const Scene s = scene(kCrossing, {"particles.count=20000"});
  EXPECT_EQ(s.order, MemoryOrder::auto_);
  EXPECT_EQ(resolve_order(s.order, 1), MemoryOrder::slots);
  EXPECT_EQ(resolve_order(s.order, 2), MemoryOrder::cells);
  EXPECT_EQ(resolve_order(MemoryOrder::slots, 4), MemoryOrder::slots);
  EXPECT_EQ(resolve_order(MemoryOrder::cells, 1), MemoryOrder::cells);
  auto e = make_engine(s, BackendKind::omp, MPI_COMM_WORLD);
  long long bad = out_of_cell_order(*e), all = 0;
  MPI_Allreduce(&bad, &all, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  if (ranks > 1)
    EXPECT_EQ(all, 0);
  else
    EXPECT_GT(all, 0);  // by id, as the particles were made
}

/// The OpenMP backend, reporting `free` bytes of free memory (0: unknown).
struct ShortOfMemory : OmpBackend {
  static inline std::size_t free = 0;
  static std::size_t free_memory() { return free; }
};

// Without room for its scratch, sort_by_cell only removes the holes (keeping the order, as
// remove_holes does) and says so; with room it removes them too and orders the slots.
TEST(Migration, CellOrderWithoutScratchOnlyRemovesHoles) {
  const Box box{0, 0, 1, 1};
  ParticleStore<double, ShortOfMemory> short_of;
  ParticleStore<double, OmpBackend> kept, sorted;
  fill_store(short_of, 5000, 0, 1);
  fill_store(kept, 5000, 0, 1);
  fill_store(sorted, 5000, 0, 1);
  ASSERT_GT(kept.holes, 0);
  ShortOfMemory::free = 1;
  EXPECT_FALSE(short_of.sort_by_cell(box));
  ShortOfMemory::free = 0;
  kept.remove_holes();
  expect_same_store(short_of, kept, 0);
  EXPECT_TRUE(sorted.sort_by_cell(box));
  EXPECT_EQ(sorted.holes, 0);
  ASSERT_EQ(sorted.slots(), kept.slots());
  std::multiset<std::uint64_t> a(sorted.id.begin(), sorted.id.begin() + std::ptrdiff_t(sorted.slots())),
      b(kept.id.begin(), kept.id.begin() + std::ptrdiff_t(kept.slots()));
  EXPECT_EQ(a, b);
  long long bad = 0, moved = 0;
  const auto cell = [&](std::size_t i) {
    return std::int64_t(std::min(int(sorted.x[i] * kOrderCells), kOrderCells - 1)) * kOrderCells +
           std::min(int(sorted.y[i] * kOrderCells), kOrderCells - 1);
  };
  for (std::size_t i = 1; i < sorted.slots(); ++i) bad += cell(i) < cell(i - 1);
  for (std::size_t i = 0; i < sorted.slots(); ++i) moved += sorted.id[i] != kept.id[i];
  EXPECT_EQ(bad, 0);
  EXPECT_GT(moved, 0);
}

// A scan's pack counts the leavers by owner and checks the count against the leavers it
// was told of: an owner that is no rank (a corrupt store) stops the exchange with an
// internal error before anything is sent (every rank has one, so every rank stops).
TEST(Migration, LeaversOfNoRankAreRefused) {
  const int rank = world_rank(), size = world_size();
  ParticleStore<double, OmpBackend> a;
  fill_store(a, 2000, rank, size);
  a.dest[7] = size + 5;
  const std::int64_t counted = std::int64_t(std::count_if(a.dest.begin(), a.dest.begin() + std::ptrdiff_t(a.slots()),
                                                          [&](int d) { return d != rank && d != kHole; }));
  PhaseTimers t;
  Migrator<double, OmpBackend> m(MPI_COMM_WORLD, false);
  try {
    m.exchange(a, false, t);
    ADD_FAILURE() << "an exchange with a leaver of no rank ran";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "internal: rank " + std::to_string(rank) + " counted " +
                                         std::to_string(counted - 1) + " leavers by owner, " +
                                         std::to_string(counted) + " in all");
    EXPECT_EQ(e.exit_code(), 3);
  }
}

// A position that is not finite (here the uniform field's x velocity times dt overflows
// to infinity, which the periodic wrap makes NaN) stops the run on every rank with exit
// code 3, naming a particle and the steps since the last look (every 32 steps, at the
// steps an output is written at, at the run's last step and before gather_particles).
TEST(Migration, NonFinitePositionsStopTheRunOnEveryRank) {
  const std::string bad =
      "[particles]\ncount = 2000\ndistribution = \"uniform\"\n[domain]\nboundary = \"periodic\"\n"
      "[field]\ntype = \"uniform\"\nu = 1e300\nv = 0.5\n[time]\ndt = 1e10\n";
  struct Case {
    std::vector<std::string> sets;
    std::int64_t steps;
    const char* message;
  };
  for (const Case& c : {Case{{"migration.exchange_every=1"}, 40, "steps 1 to 32: particle "},
                        Case{{"migration.exchange_every=4"}, 40, "steps 1 to 32: particle "},
                        Case{{"output.h5_every=5"}, 40, "steps 1 to 5: particle "},
                        Case{{"time.steps=3"}, 3, "steps 1 to 3: particle "},
                        Case{{"checkpoint.every=1"}, 3, "step 1: particle "}}) {
    const Scene s = test::scene(bad, c.sets);
    SCOPED_TRACE(c.sets[0]);
    auto e = make_engine(s, BackendKind::omp, MPI_COMM_WORLD);
    try {
      e->advance(c.steps);
      ADD_FAILURE() << "a run with non-finite positions went on";
    } catch (const Error& err) {
      const std::string m = err.what();
      EXPECT_EQ(err.exit_code(), 3);
      EXPECT_EQ(m.rfind(c.message, 0), 0u) << m;
      EXPECT_NE(m.find(" has a non-finite position (x = "), std::string::npos) << m;
      EXPECT_NE(m.find(" on rank 0: the velocity times time.dt overflows, or the field is not finite there"),
                std::string::npos)
          << m;
    }
  }
  // Before the particles leave the engine.
  auto g = make_engine(test::scene(bad), BackendKind::omp, MPI_COMM_WORLD);
  g->advance(2);
  try {
    g->gather_particles(0);
    ADD_FAILURE() << "non-finite positions were gathered";
  } catch (const Error& err) {
    EXPECT_EQ(std::string(err.what()).rfind("steps 1 to 2: particle ", 0), 0u) << err.what();
  }
  // A finite run is left alone.
  const Scene ok = test::scene("[particles]\ncount = 500\n[time]\nsteps = 20\n");
  auto e = make_engine(ok, BackendKind::omp, MPI_COMM_WORLD);
  EXPECT_NO_THROW(e->advance(20));
}

// reserve() gives the store room without changing its slots, and not where the device
// reports too little memory; growing keeps the slots in use, with and without compensation.
TEST(Migration, StoreRoomKeepsTheSlotsInUse) {
  for (bool compensated : {false, true}) {
    ParticleStore<double, ShortOfMemory> s, same;
    s.compensated = same.compensated = compensated;
    fill_store(s, 3000, 0, 1);
    fill_store(same, 3000, 0, 1);
    ShortOfMemory::free = 1;
    EXPECT_FALSE(s.reserve(10000));
    EXPECT_EQ(s.x.size(), 3000u);
    ShortOfMemory::free = 0;
    EXPECT_TRUE(s.reserve(10000));
    EXPECT_TRUE(s.reserve(20));
    EXPECT_EQ(s.x.size(), 10000u);
    EXPECT_EQ(s.dest.size(), 10000u);
    EXPECT_EQ(s.cx.size(), compensated ? 10000u : 0u);
    expect_same_store(s, same, 0);
    s.resize(40000, 0);  // past the room: grows again
    EXPECT_EQ(s.slots(), 40000u);
    s.resize(3000, 0);
    expect_same_store(s, same, 1);
  }
}

// An exchange completed behind the next advance (migration.overlap) gives the same run
// as one completed before it: the same particles in the same slots of the same ranks,
// the same exchanges and the same load records, whatever the memory scheme, fusion,
// precision or balance schedule, in runs of one advance() call and of several.
TEST(Migration, OverlappedExchangesGiveTheSameRun) {
  const std::vector<std::vector<std::string>> cases = {
      {},
      {"memory.defrag=interval", "memory.sort_interval=6"},
      {"memory.defrag=compact"},
      {"migration.exchange_every=4"},
      {"precision=float32", "compensation=kahan", "memory.defrag=interval", "memory.sort_interval=5"},
      {"particles.distribution=gaussian", "particles.sigma=0.1", "balance.mode=every", "balance.every=5"},
      // A blob that jumps subdomains: arrivals beyond the holes, stores that grow.
      {"particles.distribution=gaussian", "particles.sigma=0.05", "field.u=2.3", "field.v=-1.7", "time.dt=0.37"}};
  for (const auto& sets : cases) {
    for (const std::vector<std::int64_t>& calls : {std::vector<std::int64_t>{37}, {5, 1, 31}}) {
      std::string what;
      for (const auto& v : sets) what += v + " ";
      what += calls.size() == 1 ? "(one call)" : "(three calls)";
      auto with = [&](const char* overlap) {
        // A fixed re-sort interval unless the case sets one: the auto model's re-sorts follow
        // measured times, which differ from run to run (and move the holes).
        std::vector<std::string> all = {"memory.defrag=interval", "memory.sort_interval=9"};
        all.insert(all.end(), sets.begin(), sets.end());
        all.push_back(std::string("migration.overlap=") + overlap);
        auto e = make_engine(scene(kCrossing, all), BackendKind::omp, MPI_COMM_WORLD);
        for (std::int64_t n : calls) e->advance(n);
        return e;
      };
      auto on = with("on"), off = with("off");
      EXPECT_TRUE(on->migration_stats().overlap) << what;
      EXPECT_FALSE(off->migration_stats().overlap) << what;
      // Exchanges completed behind an advance: with nothing else due all the steps' but
      // those before a re-sort (every 9th step) and the end of a call.
      EXPECT_GT(on->migration_stats().overlapped, 0) << what;
      if (sets.empty()) {
        EXPECT_GE(on->migration_stats().overlapped, 37 - 37 / 9 - std::int64_t(calls.size())) << what;
      }
      EXPECT_EQ(off->migration_stats().overlapped, 0) << what;
      const ParticleState a = on->local_state(), b = off->local_state();
      EXPECT_EQ(a.id, b.id) << what;  // slot for slot
      EXPECT_EQ(a.x, b.x) << what;
      EXPECT_EQ(a.y, b.y) << what;
      EXPECT_EQ(a.cx, b.cx) << what;
      EXPECT_EQ(on->local_slots(), off->local_slots()) << what;
      EXPECT_EQ(on->step(), 37) << what;
      EXPECT_EQ(on->migration_stats().exchanges, off->migration_stats().exchanges) << what;
      EXPECT_EQ(on->migration_stats().sent, off->migration_stats().sent) << what;
      EXPECT_EQ(on->migration_stats().received, off->migration_stats().received) << what;
      const auto &la = on->load_history(), &lb = off->load_history();
      ASSERT_EQ(la.size(), lb.size()) << what;
      for (std::size_t i = 0; i < la.size(); ++i) {
        EXPECT_EQ(la[i].step, lb[i].step) << what << " record " << i;
        EXPECT_EQ(la[i].max, lb[i].max) << what << " record " << i;
        EXPECT_EQ(la[i].min, lb[i].min) << what << " record " << i;
        EXPECT_EQ(la[i].balanced, lb[i].balanced) << what << " record " << i;
      }
      EXPECT_EQ(on->grid().xcuts(), off->grid().xcuts()) << what;
      EXPECT_EQ(on->grid().ycuts(), off->grid().ycuts()) << what;
      const auto [n, h] = census(*on);
      EXPECT_EQ(n, 3000) << what;
      EXPECT_EQ(h, expected_checksum(3000)) << what;
      SCOPED_TRACE(what);
      if (on->step() % on->scene().exchange_every == 0) expect_owned(*on);  // owners hold after exchanges
    }
  }
}

// A trigger that reads each step's load cannot wait for an exchange in flight.
TEST(Migration, OverlapRefusesLoadTriggers) {
  for (const char* mode : {"auto", "threshold"}) {
    try {
      scene(kCrossing, {"migration.overlap=on", std::string("balance.mode=") + mode});
      ADD_FAILURE() << mode << ": accepted";
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()), std::string("test: key 'migration.overlap' = \"on\" needs balance.mode = "
                                                   "\"every\" or \"off\" (the ") +
                                           mode + " trigger reads each step's load before the next step starts)");
      EXPECT_EQ(e.exit_code(), 2);
    }
  }
  // A scene put together in code rather than parsed meets the same rule, with the same
  // message, in make_engine (validate_scene).
  Scene s = scene(kCrossing, {"migration.overlap=on"});
  s.balance.mode = BalanceMode::auto_;
  try {
    make_engine(s, BackendKind::omp, MPI_COMM_WORLD);
    ADD_FAILURE() << "the engine accepted overlap with the auto trigger";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "test: key 'migration.overlap' = \"on\" needs balance.mode = \"every\" or "
                                     "\"off\" (the auto trigger reads each step's load before the next step starts)");
    EXPECT_EQ(e.exit_code(), 2);
  }
  // auto: on for a device backend with such a trigger only; never on the host.
  auto e = make_engine(scene(kCrossing, {"balance.mode=auto"}), BackendKind::omp, MPI_COMM_WORLD);
  EXPECT_FALSE(e->migration_stats().overlap);
}

// The re-sort model weighs time only; the holes are removed as well once they outnumber
// the live particles, so a store never holds much more than twice its particles. A blob
// that jumps from rank to rank leaves holes its rank's arrivals cannot fill.
TEST(Migration, HolesNeverOutnumberTheParticlesForLong) {
  const Scene s = scene(kCrossing, {"memory.defrag=interval", "memory.sort_interval=100000", "field.u=2.3",
                                    "field.v=-1.7", "time.dt=0.37", "particles.distribution=gaussian",
                                    "particles.mean=[0.3,0.3]", "particles.sigma=0.05"});
  auto e = make_engine(s, BackendKind::omp, MPI_COMM_WORLD);
  long long worst = 0;
  for (int k = 0; k < 40; ++k) {
    e->advance(1);
    const long long excess = e->local_slots() - 2 * e->local_count();
    worst = std::max(worst, excess);
  }
  long long all_worst = 0, mine = e->resort().sorts(), all_sorts = 0;
  MPI_Allreduce(&worst, &all_worst, 1, MPI_LONG_LONG, MPI_MAX, MPI_COMM_WORLD);
  MPI_Allreduce(&mine, &all_sorts, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  if (world_size() > 1) {
    EXPECT_GT(all_sorts, 0) << "the holes never reached the live count";
  }
  EXPECT_LE(all_worst, 0) << "a store held more than twice its particles after a step";
}

TEST(Migration, IntervalModeKeepsHolesUntilTheResort) {
  // Slow enough that the holes stay below the live count (which would re-sort earlier); a
  // blob, whose ranks send more than they receive, so that arrivals do not fill every hole.
  const Scene s = scene(kCrossing, {"memory.defrag=interval", "memory.sort_interval=10", "time.dt=0.01",
                                    "particles.distribution=gaussian", "particles.mean=[0.5,0.5]",
                                    "particles.sigma=0.25"});
  auto e = make_engine(s, BackendKind::omp, MPI_COMM_WORLD);
  long long holes = 0, total = 0;
  e->advance(9);
  holes = e->local_slots() - e->local_count();
  MPI_Allreduce(&holes, &total, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  if (world_size() > 1) {
    EXPECT_GT(total, 0);
  }
  e->advance(1);  // step 10: re-sorted
  EXPECT_EQ(e->local_slots(), e->local_count());
  EXPECT_EQ(e->resort().sorts(), 1);
}

// The exchange packs from the keys the advance collected (Backend::transform_select) or
// from its own pass over the store: both give the same store and the same arrivals.
TEST(Migration, CollectedLeaversPackLikeAScanOfTheStore) {
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  using Store = ParticleStore<double, OmpBackend>;
  // 20,000 a rank: at 3 ranks and more the first round overflows the initial room (4,096 keys), so both ways
  // of packing from keys meet the scan: after an overflow and with room.
  Store a;
  fill_store(a, 20000 + 37 * std::size_t(rank), rank, size);
  Store b = a;
  PhaseTimers t;
  Migrator<double, OmpBackend> collect(MPI_COMM_WORLD, false), scan(MPI_COMM_WORLD, false);
  for (int round = 0; round < 2; ++round) {
    std::size_t room = 0;
    int shift = 32;
    std::uint64_t* keys = collect.leaver_keys(a.slots(), &room, &shift);
    const int* dest = raw(a.dest);
    const std::size_t leavers = OmpBackend::transform_select(
        a.slots(), [&](std::size_t i) { return dest[i] != rank && dest[i] != kHole ? dest[i] : -1; }, keys,
        room, shift);
    collect.exchange(a, false, t, std::int64_t(leavers),
                     leavers <= room ? LeaverKeys::collected : LeaverKeys::overflowed);
    scan.exchange(b, false, t);
    expect_same_store(a, b, round);
    for (std::size_t i = 0; i < a.slots(); ++i)  // new leavers for the second round
      if (a.dest[i] != kHole && i % 5 == 0) a.dest[i] = b.dest[i] = int((i / 5) % std::size_t(size));
  }
}

// Without compaction the arrivals go into the slots the exchange's leavers left, so a
// rank that receives as many particles as it sends keeps its slots and gains no holes;
// one that receives more appends the rest; and the particles are those of a compacting
// exchange.
TEST(Migration, ArrivalsFillTheHolesTheirLeaversLeft) {
  const int rank = world_rank(), size = world_size();
  if (size == 1) GTEST_SKIP() << "one rank sends nothing";
  using Store = ParticleStore<double, OmpBackend>;
  Store a, b;
  fill_store(a, 5000, rank, size);
  for (std::size_t i = 0; i < a.slots(); ++i)
    if (a.dest[i] != kHole) a.dest[i] = rank;  // nobody leaves yet
  b = a;
  PhaseTimers t;
  Migrator<double, OmpBackend> fill(MPI_COMM_WORLD, false), compact(MPI_COMM_WORLD, false);
  for (int round = 0; round < 2; ++round) {
    // Round 0: every rank sends 300 to the next. Round 1: rank 0 sends 500 more than it gets.
    const std::size_t send = round == 0 ? 300 : (rank == 0 ? 800 : 300);
    std::set<std::uint64_t> leaving;  // the same particles leave both stores
    for (std::size_t i = 0; i < a.slots() && leaving.size() < send; ++i)
      if (a.dest[i] == rank) {
        a.dest[i] = (rank + 1) % size;
        leaving.insert(a.id[i]);
      }
    ASSERT_EQ(leaving.size(), send);
    for (std::size_t i = 0; i < b.slots(); ++i)
      if (leaving.count(b.id[i])) b.dest[i] = (rank + 1) % size;
    const std::size_t slots = a.slots();
    const std::int64_t holes = a.holes;
    fill.exchange(a, false, t);
    compact.exchange(b, true, t);
    const std::size_t got = round == 0 ? 300 : (rank == 1 % size ? 800 : 300);
    const std::size_t extra = got > send ? got - send : 0, left = send > got ? send - got : 0;
    EXPECT_EQ(a.slots(), slots + extra) << "round " << round;
    EXPECT_EQ(a.holes, holes + std::int64_t(left)) << "round " << round;
    std::vector<std::uint64_t> ia, ib;
    for (std::size_t i = 0; i < a.slots(); ++i)
      if (a.dest[i] != kHole) {
        EXPECT_EQ(a.dest[i], rank);
        ia.push_back(a.id[i]);
      }
    for (std::size_t i = 0; i < b.slots(); ++i) ib.push_back(b.id[i]);
    std::sort(ia.begin(), ia.end());
    std::sort(ib.begin(), ib.end());
    EXPECT_EQ(ia, ib) << "round " << round;
    EXPECT_EQ(std::int64_t(ia.size()), a.live());
  }
}

// complete(..., by_caller) makes room for the arrivals and leaves their writing to the
// caller's own launch (the advance of the arrivals: Migrator::unpacker, then unpacked()):
// run over every arrival, that gives the store a plain exchange gives. An exchange after
// one whose arrivals were never written is refused with an internal error (every rank
// receives in this test, so every rank refuses before the counts' collective).
TEST(Migration, ArrivalsLeftToTheCallerAreWrittenByItsLaunch) {
  const int rank = world_rank(), size = world_size();
  if (size == 1) GTEST_SKIP() << "one rank receives nothing";
  using Store = ParticleStore<double, OmpBackend>;
  Store a;
  fill_store(a, 5000 + 11 * std::size_t(rank), rank, size);
  Store b = a;
  PhaseTimers t;
  Migrator<double, OmpBackend> caller(MPI_COMM_WORLD, false), plain(MPI_COMM_WORLD, false);
  caller.begin(a, false, t);
  const Arrivals arrived = caller.complete(a, t, false, true);
  ASSERT_GT(arrived.count, 0u);
  const auto unpack = caller.unpacker(a, arrived);
  for (std::size_t i = 0; i < arrived.count; ++i) unpack(i);
  caller.unpacked();
  plain.exchange(b, false, t);
  expect_same_store(a, b, 0);
  caller.exchange(a, false, t);  // written: the next exchange runs
  plain.exchange(b, false, t);
  expect_same_store(a, b, 1);

  std::size_t marked = 0;  // each rank sends some to the next, so each receives some
  for (std::size_t i = 0; i < a.slots(); ++i)
    if (a.dest[i] == rank && i % 7 == 0) {
      a.dest[i] = (rank + 1) % size;
      ++marked;
    }
  ASSERT_GT(marked, 0u);
  caller.begin(a, false, t);
  const Arrivals unwritten = caller.complete(a, t, false, true);
  ASSERT_GT(unwritten.count, 0u);
  try {
    caller.begin(a, false, t);
    caller.complete(a, t);
    ADD_FAILURE() << "an exchange after unwritten arrivals ran";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "internal: " + std::to_string(unwritten.count) +
                                         " arrivals of the last exchange were left to the caller to write and never "
                                         "written");
  }
}

// The room for the advance's keys follows the steps' exchanges: it grows to twice the
// leavers of a step whose advance overflowed it, and an exchange of another kind (the
// initial one, a balance's, a restart's), however large, leaves it as it is.
TEST(Migration, KeysRoomFollowsTheStepsExchangesOnly) {
  const int rank = world_rank(), size = world_size();
  if (size == 1) GTEST_SKIP() << "one rank sends nothing";
  using Store = ParticleStore<double, OmpBackend>;
  Store a;
  fill_store(a, 30000, rank, size);
  PhaseTimers t;
  Migrator<double, OmpBackend> m(MPI_COMM_WORLD, false);
  std::size_t room0 = 0;
  int shift = 32;
  m.leaver_keys(a.slots(), &room0, &shift);
  // Marks `count` live particles of a as leaving for the next rank; returns how many.
  const auto leave = [&](std::size_t count) {
    std::size_t marked = 0;
    for (std::size_t i = 0; i < a.slots() && marked < count; ++i)
      if (a.dest[i] == rank) {
        a.dest[i] = (rank + 1) % size;
        ++marked;
      }
    return marked;
  };
  const auto room = [&] {
    std::size_t r = 0;
    m.leaver_keys(a.slots(), &r, &shift);
    return r;
  };
  const long long before = a.live();
  leave(a.slots());
  m.exchange(a, true, t);  // everything moves, as in a balance
  EXPECT_EQ(room(), room0) << "an exchange of no step's advance sized the keys' room";
  const std::size_t big = leave(room0 + 1000);
  ASSERT_EQ(big, room0 + 1000);
  m.exchange(a, false, t, std::int64_t(big), LeaverKeys::overflowed);
  EXPECT_EQ(room(), 2 * big);
  leave(a.slots());
  m.exchange(a, true, t, -1, LeaverKeys::other);
  EXPECT_EQ(room(), 2 * big) << "a balance's exchange resized the keys' room";
  long long live = a.live(), total = 0, total_before = before;
  MPI_Allreduce(MPI_IN_PLACE, &total_before, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  MPI_Allreduce(&live, &total, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  EXPECT_EQ(total, total_before);
}

TEST(Communicator, EngineUsesItsOwnDuplicate) {
  const Scene s = scene(kCrossing, {"time.steps=1"});
  auto e = make_engine(s, BackendKind::omp, MPI_COMM_WORLD);
  int cmp = MPI_IDENT;
  MPI_Comm_compare(e->comm(), MPI_COMM_WORLD, &cmp);
  EXPECT_EQ(cmp, MPI_CONGRUENT);
  // Two engines on disjoint halves of the job run independently.
  MPI_Comm half;
  MPI_Comm_split(MPI_COMM_WORLD, world_rank() % 2, world_rank(), &half);
  {
    const ParticleData p = run_and_gather(s, half);
    EXPECT_EQ(p.size(), 3000u);
  }
  MPI_Comm_free(&half);
}

}  // namespace
}  // namespace drift::test
