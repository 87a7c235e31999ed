// The [[release]] tables' schedule, ids and positions (drift/release.hpp).
#include "drift/release.hpp"

#include <algorithm>

#include "drift/initial.hpp"

namespace drift {

std::int64_t releases_through(const ReleaseSpec& r, std::int64_t step) {
  const std::int64_t last = std::min(step, r.last_step);
  if (last < r.first_step) return 0;
  return (last - r.first_step) / r.every + 1;
}

bool releases_at(const ReleaseSpec& r, std::int64_t step) {
  return step >= r.first_step && step <= r.last_step && (step - r.first_step) % r.every == 0;
}

bool any_release_at(const Scene& s, std::int64_t step) {
  return std::any_of(s.releases.begin(), s.releases.end(), [&](const ReleaseSpec& r) { return releases_at(r, step); });
}

std::int64_t next_release_step(const Scene& s, std::int64_t step) {
  std::int64_t best = -1;
  for (const ReleaseSpec& r : s.releases) {
    std::int64_t c = r.first_step;
    if (step + 1 > r.first_step) c = r.first_step + (step + 1 - r.first_step + r.every - 1) / r.every * r.every;
    if (c <= r.last_step && (best < 0 || c < best)) best = c;
  }
  return best;
}

std::uint64_t released_through(const Scene& s, std::int64_t step) {
  std::uint64_t n = 0;
  for (const ReleaseSpec& r : s.releases) n += std::uint64_t(r.count) * std::uint64_t(releases_through(r, step));
  return n;
}

std::uint64_t first_release_id(const Scene& s, std::size_t r, std::int64_t step) {
  std::uint64_t id = s.initial.count + released_through(s, step - 1);
  for (std::size_t q = 0; q < r; ++q)
    if (releases_at(s.releases[q], step)) id += std::uint64_t(s.releases[q].count);
  return id;
}

Vec2<double> release_position(const ReleaseSpec& r, std::uint64_t seed, std::int64_t k, std::uint64_t id) {
  switch (r.shape) {
    case ReleaseShape::segment: {
      const double f = (double(k) + 0.5) / double(r.count);
      return {r.x0 + f * (r.x1 - r.x0), r.y0 + f * (r.y1 - r.y0)};
    }
    case ReleaseShape::box:
      return {r.x0 + (r.x1 - r.x0) * uniform01(seed, id, 0), r.y0 + (r.y1 - r.y0) * uniform01(seed, id, 1)};
    case ReleaseShape::point:
    default:
      return {r.x0, r.y0};
  }
}

}  // namespace drift
