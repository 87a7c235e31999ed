// Node copies (NodePeers) exercised on the host: the ranks of one node read each other's
// exchange buffers through Linux cross-memory attach, a stand-in for CUDA IPC, and every
// exchange must leave the store the MPI exchange leaves. Run under mpiexec at several
// rank counts.
#include <gtest/gtest.h>
#include <sys/uio.h>
#include <unistd.h>

#include <cstdint>
#include <vector>

#include "drift/detail/backend_omp.hpp"
#include "drift/detail/migration.hpp"
#include "helpers.hpp"
#include "stores.hpp"

namespace drift::test {
namespace {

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

}  // namespace
}  // namespace drift::test
