// Distributed invariants, run under mpiexec at several rank counts: nothing is
// lost or duplicated by an exchange, every particle lives on its owner, and the
// result does not depend on the number of ranks or on the memory scheme.
#include <gtest/gtest.h>
#include <sys/uio.h>
#include <unistd.h>

#include <algorithm>
#include <set>
#include <vector>

#include "drift/backend_omp.hpp"
#include "drift/initial.hpp"
#include "drift/migration.hpp"
#include "helpers.hpp"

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
  // A scene put together in code rather than parsed meets the same rule in the engine.
  Scene s = scene(kCrossing, {"migration.overlap=on"});
  s.balance.mode = BalanceMode::auto_;
  try {
    make_engine(s, BackendKind::omp, MPI_COMM_WORLD);
    ADD_FAILURE() << "the engine accepted overlap with the auto trigger";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "migration.overlap = \"on\" needs balance.mode = \"every\" or \"off\"");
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

/// n slots with positions and ids from (rank, slot): about a third leave, to any rank,
/// and a few are holes already.
template <class Backend>
void fill_store(ParticleStore<double, Backend>& a, std::size_t n, int rank, int size) {
  a.resize(n, rank);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint64_t h = mix64(i * 131 + std::uint64_t(rank));
    a.x[i] = double(h % 1000) / 1000;
    a.y[i] = double((h >> 20) % 1000) / 1000;
    a.id[i] = std::uint64_t(rank) * 100000 + i;
    a.dest[i] = h % 97 == 0 ? kHole : (h % 3 == 0 ? int((h >> 40) % std::uint64_t(size)) : rank);
  }
  a.holes = 0;
  for (std::size_t i = 0; i < n; ++i) a.holes += a.dest[i] == kHole;
}

/// The same slots, holes, ids, owners and positions (bitwise).
template <class A, class B>
void expect_same_store(const A& a, const B& b, int round) {
  ASSERT_EQ(a.slots(), b.slots()) << "round " << round;
  EXPECT_EQ(a.holes, b.holes) << "round " << round;
  for (std::size_t i = 0; i < a.slots(); ++i) {
    ASSERT_EQ(a.id[i], b.id[i]) << "slot " << i << ", round " << round;
    ASSERT_EQ(a.dest[i], b.dest[i]) << "slot " << i << ", round " << round;
    ASSERT_EQ(a.x[i], b.x[i]) << "slot " << i << ", round " << round;
    ASSERT_EQ(a.y[i], b.y[i]) << "slot " << i << ", round " << round;
  }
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
  caller.begin(a, false, t);
  try {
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

/// The OpenMP backend with node copies through Linux cross-memory attach
/// (process_vm_readv): a host stand-in for CUDA IPC, so that the node-copy protocol
/// of NodePeers (two alternating buffers, replacements, runs split between node
/// copies and MPI) is exercised where there is no GPU.
struct CrossMemoryBackend : OmpBackend {
  struct PeerMemory {
    struct Handle {
      pid_t pid;
      std::uintptr_t base;
    };
    using Mapping = Handle;
    static bool export_handle(const void* base, Handle* h) {
      *h = {::getpid(), reinterpret_cast<std::uintptr_t>(base)};
      return true;
    }
    static bool read(const Mapping& m, void* dst, std::size_t offset, std::size_t bytes) {
      iovec local{dst, bytes}, remote{reinterpret_cast<void*>(m.base + offset), bytes};
      return ::process_vm_readv(m.pid, &local, 1, &remote, 1, 0) == ssize_t(bytes);
    }
    static bool open(const Handle& h, Mapping* m) {
      char byte;
      *m = h;
      return read(h, &byte, 0, 1);  // fails where the kernel forbids reading a sibling
    }
    static void close(const Mapping&) {}
    static void copy_async(void* dst, const Mapping& m, std::size_t offset, std::size_t bytes) {
      if (bytes && !read(m, dst, offset, bytes)) throw Error("process_vm_readv failed", 3);
    }
    /// The peer's bytes read into `scratch` (another process's memory is not addressable here).
    static const void* view(const Mapping& m, std::size_t offset, std::size_t bytes,
                            std::vector<unsigned char>& scratch) {
      scratch.resize(bytes);
      copy_async(scratch.data(), m, offset, bytes);
      return scratch.data();
    }
    static void wait() {}
  };
};

// Node copies deliver exactly what MPI does, exchange after exchange: rounds of few and
// of many leavers (the send buffers are replaced while peers map the old ones), a round
// with none, with and without compaction.
TEST(Migration, NodeCopiesDeliverWhatMpiDoes) {
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  ParticleStore<double, CrossMemoryBackend> a;
  ParticleStore<double, OmpBackend> b;
  fill_store(a, 3000 + 17 * std::size_t(rank), rank, size);
  fill_store(b, 3000 + 17 * std::size_t(rank), rank, size);
  PhaseTimers t;
  Migrator<double, CrossMemoryBackend> nodes(MPI_COMM_WORLD, false, NodeCopy::auto_);
  Migrator<double, OmpBackend> mpi(MPI_COMM_WORLD, false, NodeCopy::off);
  if (size > 1 && !nodes.stats().node_copy) GTEST_SKIP() << "this kernel does not let ranks read each other";
  EXPECT_EQ(nodes.stats().node_copy, size > 1);
  // Percent of the live slots sent away each round (to any rank, itself included).
  for (int round = 0; round < 7; ++round) {
    const int percent[] = {1, 60, 0, 5, 90, 2, 30};
    for (std::size_t i = 0; i < a.slots(); ++i) {
      if (a.dest[i] == kHole) continue;
      const std::uint64_t h = mix64(i * 7919 + std::uint64_t(round * 1000 + rank));
      if (int(h % 100) < percent[round]) a.dest[i] = b.dest[i] = int((h >> 32) % std::uint64_t(size));
    }
    const bool compact = round % 2 == 1;
    nodes.exchange(a, compact, t);
    mpi.exchange(b, compact, t);
    expect_same_store(a, b, round);
  }
  // Exchanges that fit the buffers there are replace none, and the handles stay put.
  const MigrationStats grown = nodes.stats();
  for (int round = 7; round < 12; ++round) {
    for (std::size_t i = 0; i < a.slots(); ++i)
      if (a.dest[i] != kHole && mix64(i * 31 + std::uint64_t(round)) % 100 == 0)
        a.dest[i] = b.dest[i] = (rank + 1) % size;
    nodes.exchange(a, false, t);
    mpi.exchange(b, false, t);
    expect_same_store(a, b, round);
  }
  EXPECT_EQ(nodes.stats().exchanges, grown.exchanges + 5);
  EXPECT_EQ(nodes.stats().handle_exchanges, grown.handle_exchanges) << "buffer handles sent again unchanged";
  if (size > 1) {
    EXPECT_GT(grown.handle_exchanges, 0);
    EXPECT_LT(grown.handle_exchanges, grown.exchanges);
  }
  EXPECT_EQ(nodes.stats().messages, 0) << "one node: nothing goes through MPI";
  long long copies = nodes.stats().node_copies, messages = mpi.stats().messages;
  MPI_Allreduce(MPI_IN_PLACE, &copies, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, &messages, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  EXPECT_EQ(copies, messages);
  if (size > 1) {
    EXPECT_GT(copies, 0);
  }
}

// One-off exchanges larger than the node-copy send buffers go in rounds through them
// (NodePeers::begin()) instead of replacing them: with a window of 128 records, the
// first such exchange replaces the empty buffers by windows, the later ones replace
// none (no handles travel) and still deliver what MPI does, with and without
// compensation, compaction or a step's exchange between them.
TEST(Migration, OneOffExchangesGoThroughTheNodeBuffersInRounds) {
  const int rank = world_rank(), size = world_size();
  if (size == 1) GTEST_SKIP() << "one rank sends nothing";
  for (const bool comp : {false, true}) {
    ParticleStore<double, CrossMemoryBackend> a;
    ParticleStore<double, OmpBackend> b;
    a.compensated = b.compensated = comp;
    fill_store(a, 4000 + 23 * std::size_t(rank), rank, size);
    fill_store(b, 4000 + 23 * std::size_t(rank), rank, size);
    if (comp)
      for (std::size_t i = 0; i < a.slots(); ++i) {
        a.cx[i] = b.cx[i] = 1e-17 * double(i % 13);
        a.cy[i] = b.cy[i] = -1e-17 * double(i % 7);
      }
    const std::size_t window = 128 * PackedRecord<double>{comp}.bytes();
    PhaseTimers t;
    Migrator<double, CrossMemoryBackend> nodes(MPI_COMM_WORLD, false, NodeCopy::auto_, window);
    Migrator<double, OmpBackend> mpi(MPI_COMM_WORLD, false, NodeCopy::off);
    if (!nodes.stats().node_copy) GTEST_SKIP() << "this kernel does not let ranks read each other";
    MigrationStats first{};
    for (int round = 0; round < 6; ++round) {
      // Rounds 0, 1, 3 and 5 move many particles (one-off exchanges); round 2 is a step's
      // exchange of more than a window; round 4 sends nothing.
      const int percent[] = {70, 50, 10, 90, 0, 40};
      for (std::size_t i = 0; i < a.slots(); ++i) {
        if (a.dest[i] == kHole) continue;
        const std::uint64_t h = mix64(i * 104729 + std::uint64_t(round * 1000 + rank));
        if (int(h % 100) < percent[round]) a.dest[i] = b.dest[i] = int((h >> 32) % std::uint64_t(size));
      }
      const LeaverKeys keys = round == 2 ? LeaverKeys::overflowed : LeaverKeys::other;
      const bool compact = round == 3;
      nodes.exchange(a, compact, t, -1, keys);
      mpi.exchange(b, compact, t, -1, keys);
      expect_same_store(a, b, round);
      if (comp)
        for (std::size_t i = 0; i < a.slots(); ++i) {
          ASSERT_EQ(a.cx[i], b.cx[i]) << "slot " << i << ", round " << round;
          ASSERT_EQ(a.cy[i], b.cy[i]) << "slot " << i << ", round " << round;
        }
      if (round == 1) first = nodes.stats();
    }
    const MigrationStats& last = nodes.stats();
    EXPECT_EQ(last.messages, 0) << "one node: nothing goes through MPI";
    EXPECT_EQ(first.window_exchanges, 2) << "the first two exchanges went in rounds";
    EXPECT_EQ(last.window_exchanges, 4) << "every one-off exchange that moved particles went in rounds";
    // The windows the first exchange made carry the later ones: round 2 (a step's) grows
    // its own buffer, and no one-off exchange replaces one.
    EXPECT_EQ(first.handle_exchanges, 1);
    EXPECT_EQ(last.handle_exchanges, 2);
  }
}

/// CrossMemoryBackend as if its memory were a device's with an MPI that is not CUDA-aware:
/// what goes through MPI is staged in HostBuffers, whose reservations are counted.
struct StagedBackend : CrossMemoryBackend {
  static constexpr bool memory_is_host = false;
  static inline std::size_t reserved = 0;  ///< bytes asked of every HostBuffer so far
  class HostBuffer : public OmpBackend::HostBuffer {
   public:
    void* reserve(std::size_t bytes) {
      reserved += bytes;
      return OmpBackend::HostBuffer::reserve(bytes);
    }
  };
};

// Through MPI without CUDA-aware support the runs are staged in host buffers; with node
// copies for every peer nothing is staged at all. Both deliver what the plain exchange does.
TEST(Migration, StagingCoversOnlyWhatGoesThroughMpi) {
  const int rank = world_rank(), size = world_size();
  if (size == 1) GTEST_SKIP() << "one rank sends nothing";
  ParticleStore<double, StagedBackend> a, b;
  ParticleStore<double, OmpBackend> ref;
  fill_store(a, 5000 + 13 * std::size_t(rank), rank, size);
  fill_store(b, 5000 + 13 * std::size_t(rank), rank, size);
  fill_store(ref, 5000 + 13 * std::size_t(rank), rank, size);
  PhaseTimers t;
  Migrator<double, StagedBackend> nodes(MPI_COMM_WORLD, false, NodeCopy::auto_);
  Migrator<double, StagedBackend> staged(MPI_COMM_WORLD, false, NodeCopy::off);
  Migrator<double, OmpBackend> mpi(MPI_COMM_WORLD, false, NodeCopy::off);
  if (!nodes.stats().node_copy) GTEST_SKIP() << "this kernel does not let ranks read each other";
  std::size_t by_nodes = 0, by_mpi = 0;
  for (int round = 0; round < 3; ++round) {
    StagedBackend::reserved = 0;
    nodes.exchange(a, false, t);
    by_nodes += StagedBackend::reserved;
    StagedBackend::reserved = 0;
    staged.exchange(b, false, t);
    by_mpi += StagedBackend::reserved;
    mpi.exchange(ref, false, t);
    expect_same_store(a, ref, round);
    expect_same_store(b, ref, round);
    for (std::size_t i = 0; i < ref.slots(); ++i)  // new leavers for the next round
      if (ref.dest[i] != kHole && i % 7 == std::size_t(round))
        a.dest[i] = b.dest[i] = ref.dest[i] = int((i / 7 + std::size_t(rank) + 1) % std::size_t(size));
  }
  EXPECT_EQ(by_nodes, 0u) << "node copies for every peer: nothing to stage";
  EXPECT_GT(by_mpi, 0u);
  EXPECT_GT(staged.stats().messages, 0);
}

/// A backend whose peers' buffers cannot be mapped (as where CUDA IPC is refused).
struct UnmappableBackend : OmpBackend {
  struct PeerMemory : CrossMemoryBackend::PeerMemory {
    static bool open(const Handle&, Mapping*) { return false; }
  };
};

// Node copies required where the ranks cannot map each other: every rank of the node
// refuses with the same message and exit code 2; with `auto` the exchange goes through MPI.
TEST(Migration, RequiredNodeCopiesThatCannotMapAreRefused) {
  const int size = world_size();
  try {
    Migrator<double, UnmappableBackend> m(MPI_COMM_WORLD, false, NodeCopy::on);
    EXPECT_EQ(size, 1) << "no error on " << size << " ranks";
    EXPECT_FALSE(m.stats().node_copy);  // one rank: nobody to copy from
  } catch (const Error& e) {
    EXPECT_GT(size, 1);
    EXPECT_EQ(e.exit_code(), 2);
    EXPECT_STREQ(e.what(),
                 "migration.node_copy = \"on\": the ranks of this node cannot map each other's device memory "
                 "(CUDA IPC); use \"auto\" or \"off\" to exchange through MPI");
  }
  Migrator<double, UnmappableBackend> fallback(MPI_COMM_WORLD, false, NodeCopy::auto_);
  EXPECT_FALSE(fallback.stats().node_copy);
}

// A big exchange (as a balance that moves most of the particles) leaves the exchange's
// buffers the size of what it moved; the few-leaver exchanges after it give that memory
// back (buffer_policy.hpp), through MPI and by node copies, and still deliver alike.
TEST(Migration, BuffersShrinkBackAfterABigExchange) {
  const int rank = world_rank(), size = world_size();
  if (size == 1) GTEST_SKIP() << "one rank sends nothing";
  // More than kBufferSpare * kBufferFloor particles a rank, so that the buffers are oversized after.
  const std::size_t n = kBufferSpare * kBufferFloor + 50000;
  ParticleStore<double, CrossMemoryBackend> a;
  ParticleStore<double, OmpBackend> b;
  fill_store(a, n, rank, size);
  fill_store(b, n, rank, size);
  PhaseTimers t;
  Migrator<double, CrossMemoryBackend> nodes(MPI_COMM_WORLD, false, NodeCopy::auto_);
  Migrator<double, OmpBackend> mpi(MPI_COMM_WORLD, false, NodeCopy::off);
  const bool copies = nodes.stats().node_copy;  // false where the kernel forbids reading a sibling
  const long long before = a.live();
  for (int round = 0; round < 6; ++round) {
    for (std::size_t i = 0; i < a.slots(); ++i) {
      if (a.dest[i] == kHole) continue;
      const bool leaves = round == 0 || mix64(i * 31 + std::uint64_t(round)) % 100 == 0;  // all, then 1 %
      if (leaves) a.dest[i] = b.dest[i] = (rank + 1 + int(i % std::size_t(size - 1))) % size;
    }
    // The big exchange is a one-off (as a balance's); the few-leaver ones are steps'.
    const LeaverKeys keys = round == 0 ? LeaverKeys::other : LeaverKeys::overflowed;
    if (copies) nodes.exchange(a, round % 2 == 1, t, -1, keys);
    mpi.exchange(b, round % 2 == 1, t, -1, keys);
    if (copies) expect_same_store(a, b, round);
    if (round == 0) {
      EXPECT_GT(std::size_t(mpi.stats().buffer_bytes), n * PackedRecord<double>{false}.bytes());
      if (copies) {
        EXPECT_GT(std::size_t(nodes.stats().buffer_bytes), n * PackedRecord<double>{false}.bytes());
      }
    }
  }
  long long live = b.live(), total = 0, total_before = before;
  MPI_Allreduce(MPI_IN_PLACE, &total_before, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  MPI_Allreduce(&live, &total, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  EXPECT_EQ(total, total_before);
  // Two exchanges replace both node-copy buffers; the replaced ones are freed two later.
  EXPECT_LT(mpi.stats().buffer_bytes * 20, mpi.stats().buffer_bytes_peak)
      << mpi.stats().buffer_bytes << " bytes held after a peak of " << mpi.stats().buffer_bytes_peak;
  if (copies) {
    EXPECT_LT(nodes.stats().buffer_bytes * 20, nodes.stats().buffer_bytes_peak)
        << nodes.stats().buffer_bytes << " bytes held after a peak of " << nodes.stats().buffer_bytes_peak;
  }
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
