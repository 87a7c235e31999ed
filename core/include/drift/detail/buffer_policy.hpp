// How the exchange's buffers follow the exchanges (Migrator, NodePeers, the pinned MPI
// staging buffers): each grows to what an exchange needs and keeps that room, so that the
// steps' exchanges allocate nothing; it gives its memory back once it holds more than
// kBufferSpare times what an exchange needs. A balance that moved most of a rank's
// particles leaves buffers the size of those particles behind, which the next step's
// exchange then replaces with ones of its own size.
#pragma once

#include <algorithm>
#include <cstddef>

namespace drift {

/// Sizes (elements or bytes) below this many times kBufferSpare are never given back.
constexpr std::size_t kBufferFloor = std::size_t(1) << 16;
/// How many times what an exchange needs a buffer may hold before it is given back.
constexpr std::size_t kBufferSpare = 16;

/// Whether a buffer of `have` is oversized for an exchange that needs `need`.
constexpr bool buffer_oversized(std::size_t have, std::size_t need) {
  return have > kBufferSpare * std::max(need, kBufferFloor);
}

/// The least room (bytes) a node-copy send buffer keeps to carry a larger one-off exchange
/// in rounds through it rather than be replaced (NodePeers::begin()).
constexpr std::size_t kNodeWindowBytes = std::size_t(256) << 20;

/// Makes `v` (a vector of the backend) at least `need` long: it grows when shorter, keeping
/// its elements, and is replaced by one of exactly `need` (its elements dropped) when
/// oversized.
template <class V>
void fit_buffer(V& v, std::size_t need) {
  if (buffer_oversized(v.capacity(), need)) V().swap(v);
  if (v.size() < need) v.resize(need);
}

/// fit_buffer() for a buffer whose elements need not be kept: one with too little room is
/// replaced rather than grown, so that nothing is copied into the new one.
template <class V>
void fit_scratch(V& v, std::size_t need) {
  if (v.capacity() < need) V().swap(v);
  fit_buffer(v, need);
}

}  // namespace drift
