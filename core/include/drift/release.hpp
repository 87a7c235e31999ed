// Particles that join a run: the [[release]] tables' schedule, ids and positions. All of
// it is a pure function of the scene and the step, the same on every rank and for any
// rank count, so that a restart needs no state of its own for it.
//
// Schedule: table r releases `count` particles at the steps first_step, first_step +
// every, ... up to last_step (the first step at or after `start`, the last at or before
// `stop`), after that step's advance (step 0: before the first).
// Ids: the initial particles have 0 .. particles.count - 1; the released ones follow in
// release order: by step, then by table (the file's order), then particle k of the table.
#pragma once

#include <cstdint>

#include "drift/macros.hpp"
#include "drift/scene.hpp"

namespace drift {

/// Releases of table `r` at steps <= step (0 before its first).
std::int64_t releases_through(const ReleaseSpec& r, std::int64_t step);
/// Whether table `r` releases at `step`.
bool releases_at(const ReleaseSpec& r, std::int64_t step);
/// Whether any table releases at `step`.
bool any_release_at(const Scene& s, std::int64_t step);
/// The first step after `step` at which a table releases (-1 when none does).
std::int64_t next_release_step(const Scene& s, std::int64_t step);
/// Particles released at steps <= step, over every table.
std::uint64_t released_through(const Scene& s, std::int64_t step);
/// The id of the first particle table `r` (its index) releases at `step` (releases_at).
std::uint64_t first_release_id(const Scene& s, std::size_t r, std::int64_t step);
/// Where particle k (of id `id`) of a release of table `r` starts.
Vec2<double> release_position(const ReleaseSpec& r, std::uint64_t seed, std::int64_t k, std::uint64_t id);

}  // namespace drift
