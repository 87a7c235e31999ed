// Stores built by hand for the exchange's tests (test_migration, test_node_copies).
#pragma once

#include <gtest/gtest.h>

#include <cstdint>

#include "drift/initial.hpp"
#include "drift/detail/particles.hpp"

namespace drift::test {

/// n slots with positions and ids from (rank, slot): about a third leave, to any rank,
/// and a few are holes already.
template <class Backend>
inline void fill_store(ParticleStore<double, Backend>& a, std::size_t n, int rank, int size) {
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
inline void expect_same_store(const A& a, const B& b, int round) {
  ASSERT_EQ(a.slots(), b.slots()) << "round " << round;
  EXPECT_EQ(a.holes, b.holes) << "round " << round;
  for (std::size_t i = 0; i < a.slots(); ++i) {
    ASSERT_EQ(a.id[i], b.id[i]) << "slot " << i << ", round " << round;
    ASSERT_EQ(a.dest[i], b.dest[i]) << "slot " << i << ", round " << round;
    ASSERT_EQ(a.x[i], b.x[i]) << "slot " << i << ", round " << round;
    ASSERT_EQ(a.y[i], b.y[i]) << "slot " << i << ", round " << round;
  }
}

}  // namespace drift::test
